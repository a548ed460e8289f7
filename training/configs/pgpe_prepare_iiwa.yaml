# PGPE on the prepare theta (not shipped, see the issue notes; `airhockey train pgpe --config THIS --workers 1`).
skill: prepare
robot: iiwa
generations: 25
pairs: 6
episodes: 6
sigma_init: 0.3
sigma_min: 0.02
sigma_max: 1.0
lr_mu: 0.2
lr_sigma: 0.1
noise: true
horizon: 300
seed: 0
