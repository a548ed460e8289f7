# SAC for the counter-attack skill on the iiwa (the shipped run; `airhockey train sac --config THIS`).
# Sized for a 2-core machine: one worker, a residual policy on top of the strike fallback (residual
# 0.4 of the action box), the seed's curriculum shape over 60 epochs of 30 episodes.
task: counter_attack
robot: iiwa
total_steps: 250000
n_envs: 1
learning_rate: 0.0003
buffer_size: 250000
batch_size: 256
gamma: 0.99
tau: 0.005
learning_starts: 5000
train_freq: 1
gradient_steps: 1
hidden: [128, 128]
ent_coef: auto_0.1
episodes_per_epoch: 30
curriculum_epochs: 60
noise: true
horizon: 150
checkpoint_every: 25000
residual: 0.4
torch_threads: 1
init_log_std: -1.5
seed: 0
