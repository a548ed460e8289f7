# SAC for the defend skill on the iiwa (`airhockey train sac --config THIS`): the run on record in
# models/policies/iiwa/defend_training/ (config, CSV log, learning curve, summary, evaluation).
# A residual policy on top of the along-path catch of DefendConfig (the policy file names it),
# 0.4 of the action box, starting from a zero mean; the seed's curriculum shape over 50 epochs
# of 30 episodes, with the hard level's speeds widened to 1-5 m/s so that it covers the SPEC
# section 7 defend starts (1-3 m/s); a bonus for the SPEC success. Sized for a 2-core machine: one
# worker, 120k env steps (1 622 s at 74 env steps/s, sharing the cores with evaluations).
# Measured with the harness, every checkpoint stops fewer pucks than the catch alone, so the
# defend skill runs the catch by default and the policy stays on record
# (defend_training/residual_policy_120k.pt; load it with SkillConfigs(policies={"defend": PATH})).
task: defend
robot: iiwa
total_steps: 120000
n_envs: 1
learning_rate: 0.0003
buffer_size: 120000
batch_size: 256
gamma: 0.99
tau: 0.005
learning_starts: 5000
train_freq: 1
gradient_steps: 1
hidden: [128, 128]
ent_coef: auto_0.1
episodes_per_epoch: 30
curriculum_epochs: 50
curriculum_levels: {hard: {speed: [1.0, 5.0]}}
noise: true
horizon: 150
rewards: {success_bonus: 50.0}
checkpoint_every: 20000
residual: 0.4
torch_threads: 1
init_log_std: -1.5
seed: 0
