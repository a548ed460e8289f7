# SAC for the defend skill on the iiwa (`airhockey train sac --config THIS`): the run on record in
# models/policies/iiwa/defend_training/ (config, CSV log, learning curve, summary, evaluation).
# A residual policy on top of the along-path catch of DefendConfig (the policy file names it),
# 0.1 of the action box, starting from a zero mean. The env sees the commanded joints (as the
# defend task's agent does) and hands over to Home when the skill's done rule fires, so that a
# training episode is scored as the agent's would be. The seed's curriculum shape over 48 epochs
# of 30 episodes, on levels that end at SPEC section 7's defend starts (hard) from slower, straighter
# ones (easy); a bonus for the SPEC success. Sized for a 2-core machine: one worker, 100k env steps
# (the run on record: 1 337 s at 75 env steps/s, on the catch that is done once the catch shows in
# the puck's motion).
# Not shipped: the policy stops fewer pucks than the catch alone, by about 1 % (harness, 200
# episodes a seed: seeds 0-5 1 103 / 1 200 against 1 110 with the switcher's fast-approach start,
# 1 020 against 1 031 before it; seeds 6-9 716 / 800 against 728; the report's 300 episodes 271
# against 275; over the 2 300 paired episodes 28 gained and 51 lost). The run before this one, on
# the catch that ended at the contact flag: 671 / 800 against 683 on seeds 0-3. Resumed to 200k
# steps (`--resume`, total_steps 200000) it did no better: 160k / 200k scored 358 / 361 of 400 on
# seeds 4 / 5 against 365 for both the 100k policy and the catch alone. So the defend skill runs
# the catch by default and the policy stays on record (defend_training/residual_policy_100k.pt;
# load it with SkillConfigs(policies={"defend": PATH})).
task: defend
robot: iiwa
total_steps: 100000
n_envs: 1
learning_rate: 0.0003
buffer_size: 100000
batch_size: 256
gamma: 0.99
tau: 0.005
learning_starts: 3000
train_freq: 1
gradient_steps: 1
hidden: [128, 128]
ent_coef: auto_0.1
episodes_per_epoch: 30
curriculum_epochs: 48
curriculum_levels:
  easy: {x: [0.45, 0.65], y: 0.4, speed: [1.0, 2.0], heading: 0.2}
  hard: {x: [0.29, 0.65], y: 0.4, speed: [1.0, 3.0], heading: 0.5}
noise: true
horizon: 500
rewards: {success_bonus: 50.0}
checkpoint_every: 20000
residual: 0.1
torch_threads: 1
init_log_std: -1.5
commanded_joints: true
hand_over: true
seed: 0
