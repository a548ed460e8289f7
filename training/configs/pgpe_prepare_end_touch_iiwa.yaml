# PGPE on the prepare skill's end-wall touch (`airhockey train pgpe --config THIS --workers 2`):
# theta stays at the reference's, and the search is over PrepareConfig.end_touch_gap (off by
# default; the search starts at 0.03 m) and end_touch_margin, scored on the harness's prepare
# episodes (seeds 15000 + generation, 64 a generation) played by the prepare task's hierarchical
# agent, noise on, agent step fixed at 1 ms.
# Shipped (models/theta/iiwa/prepare.json). This file's run: 3 107 s on 2 workers beside other
# evaluations (241 env steps/s), 4 generations of 6 evaluations (mu, 2 pairs, the default), 1 536
# episodes; end_touch_gap 0.03 -> 0.0273 -> 0.0273 -> 0.0306, end_touch_margin 0.0025 -> 0.00245
# -> 0.00245 -> 0.00248; mu against the default on each generation's episodes +0.79 / +0.79 /
# +0.16 / 0.00 fitness points (10 a success). Its sigma went to its clips after generation 1, in
# which no sample scored apart from another (the update then divided by 1e-8; fixed since: such a
# generation moves nothing, and sigma's baseline is now mu on the same episodes, not a running
# mean, so the file does not replay the run exactly); mu's steps were not affected. Held out
# (harness seeds 0-3, 200 episodes each, `--fixed-step-ms 1`): 589 / 800 against 553 / 800 (40
# gained, 4 lost).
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
parameters: [end_touch_gap, end_touch_margin]
start: {end_touch_gap: 0.03}
tune_theta: false
seed: 15
