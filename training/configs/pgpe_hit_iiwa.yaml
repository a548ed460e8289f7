# PGPE on the hit theta (not shipped, see the issue notes; `airhockey train pgpe --config THIS --workers 1`).
skill: hit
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
horizon: 250
seed: 0
