# SAC for the defend skill on the iiwa (the shipped run; `airhockey train sac --config THIS`).
# Sized for a 2-core machine: one worker, 100k env steps, the seed's curriculum shape over 60 epochs
# of 30 episodes.
task: defend
robot: iiwa
total_steps: 100000
n_envs: 1
learning_rate: 0.0003
buffer_size: 100000
batch_size: 256
gamma: 0.99
tau: 0.005
learning_starts: 5000
train_freq: 1
gradient_steps: 1
hidden: [128, 128]
ent_coef: auto
episodes_per_epoch: 30
curriculum_epochs: 60
noise: true
horizon: 150
checkpoint_every: 25000
seed: 0
