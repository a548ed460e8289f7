# PGPE on the hit skill (`airhockey train pgpe --config THIS --workers 2`): theta and four
# parameters of the meeting strike's aim and timing, scored on the harness's hit episodes (seeds
# 11000 + generation, 30 a generation) played by the hit task's hierarchical agent, noise on.
# Not shipped: this run (9 generations, 2 721 s on 2 workers, 265 env steps/s, at commit 2aa68c8,
# before the default-tracking column) moved theta to [0.01025, 0.03167, 0.0002868, 8.707e-05]
# and strike_speed 1.388, mallet_restitution 0.4656, strike_lead 0.2034, head_on_strike_lead
# 0.1547 (from 1.3 / 0.45 / 0.2 / 0.15). On the held-out harness seeds 0-3 (`airhockey evaluate
# --task hit --episodes 200 --seed S`, with the hit's brake) it scored 164 / 151 / 152 / 158 =
# 625 / 800 against the default's 166 / 151 / 154 / 157 = 628 / 800.
skill: hit
robot: iiwa
generations: 9
pairs: 6
episodes: 30
sigma_init: 0.15
sigma_min: 0.02
sigma_max: 1.0
lr_mu: 1.0
lr_sigma: 0.1
noise: true
horizon: 500
parameters: [strike_speed, mallet_restitution, strike_lead, head_on_strike_lead]
seed: 11
