# SAC for the home skill on the iiwa, from harvested start configurations.
task: home
robot: iiwa
total_steps: 60000
n_envs: 1
learning_rate: 0.0003
buffer_size: 60000
batch_size: 256
gamma: 0.98
tau: 0.005
learning_starts: 3000
hidden: [128, 128]
ent_coef: auto
episodes_per_epoch: 30
curriculum_epochs: 60
noise: true
horizon: 100
checkpoint_every: 20000
seed: 0
