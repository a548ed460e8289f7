# PGPE on the hit theta (`airhockey train pgpe --config THIS --workers 2`). Not shipped: this run
# (12 generations, 880 s on 2 workers; the hit skill with the meeting strike, the fitness counting
# goals after the shot reading) moved theta to [0.01056, 0.03629, 0.0003068, 9.231e-05] (from
# [0.00982, 0.0301, 0.000296, 8.82e-05]), and on 300 held-out noise-on starts (seed 5) that theta
# scored 127 goals against the default's 134 (DiffIK speed headroom 0.8, strike_speed 1.0), and
# 165 against 166 on the skill as shipped (headroom 0.95, strike_speed 1.3).
skill: hit
robot: iiwa
generations: 12
pairs: 6
episodes: 24
sigma_init: 0.3
sigma_min: 0.02
sigma_max: 1.0
lr_mu: 1.0
lr_sigma: 0.1
noise: true
horizon: 250
seed: 0
