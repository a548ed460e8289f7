# SAC for the defend skill on the iiwa: the shipped run (`airhockey train sac --config THIS`,
# models/policies/iiwa/defend.pt and its record in models/policies/iiwa/defend_training/).
# Sized for a 2-core machine: one worker, 200k env steps (1 908 s at 105 env steps/s); a residual
# policy on top of the intercept fallback of DefendConfig (line R x 0.72, meet speed -0.4; the
# policy file names it), 0.4 of the action box, starting from a zero mean; the seed's curriculum
# shape over 50 epochs of 30 episodes, with the hard level's speeds widened to 1-5 m/s so that it
# covers the SPEC section 7 defend starts (1-3 m/s); a bonus for the SPEC success (the puck stopped
# or controlled on our half). The shipped policy is the run's 175k checkpoint (see summary.json).
task: defend
robot: iiwa
total_steps: 200000
n_envs: 1
learning_rate: 0.0003
buffer_size: 200000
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
checkpoint_every: 25000
residual: 0.4
torch_threads: 1
init_log_std: -1.5
seed: 0
