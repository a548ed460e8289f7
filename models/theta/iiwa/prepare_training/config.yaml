skill: prepare
robot: iiwa
generations: 4
pairs: 2
episodes: 64
sigma_init: 0.2
sigma_min: 0.02
sigma_max: 1.0
lr_mu: 2.0
lr_sigma: 0.1
noise: true
horizon: 500
parameters:
- end_touch_gap
- end_touch_margin
start:
  end_touch_gap: 0.03
tune_theta: false
track_default: true
seed: 15
