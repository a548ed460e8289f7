skill: hit
robot: iiwa
generations: 6
pairs: 3
episodes: 100
sigma_init: 0.15
sigma_min: 0.02
sigma_max: 1.0
lr_mu: 2.0
lr_sigma: 0.1
noise: true
horizon: 500
parameters:
- wall_wait_y
tune_theta: false
track_default: true
seed: 14
