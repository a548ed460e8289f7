# PGPE on the hit skill (`airhockey train pgpe --config THIS --workers 2`): theta, the circling
# clearance (the strike's run), the meeting's assumed strike speed and the alignment angle, scored
# on the harness's hit episodes (seeds 12000 + generation, 50 a generation) played by the hit
# task's hierarchical agent, noise on, agent step fixed at 1 ms.
# Not shipped. The last run (this file, at commit cdb0666: 6 generations, 60 evaluations of 50
# episodes, 987 s on 2 workers, 614 env steps/s) moved theta to [0.01063, 0.03162, 0.0003161,
# 9.179e-05] and circle_clearance 0.0510, strike_speed 1.364, aligned_deg 2.564 (from 0.06 / 1.3
# / 2.5). Its fitness of mu stayed level with the default's on each generation's episodes (78.85
# -> 78.66; the default 78.85 -> 78.43). On the held-out harness seeds 0-3 (`airhockey evaluate
# --task hit --episodes 200 --seed S --workers 2`, the run shipped into a scratch checkout) it
# scored 165 / 164 / 159 / 158 = 646 / 800 against the default's 161 / 163 / 159 / 162 = 645 /
# 800: 11 episodes won and 10 lost, level. The run before (seeds 11000 +, 30 episodes, 9
# generations, theta with strike_speed, mallet_restitution, strike_lead and head_on_strike_lead,
# at commit 2aa68c8) scored 625 / 800 against 628 / 800.
skill: hit
robot: iiwa
generations: 6
pairs: 4
episodes: 50
sigma_init: 0.15
sigma_min: 0.02
sigma_max: 1.0
lr_mu: 1.0
lr_sigma: 0.1
noise: true
horizon: 500
parameters: [circle_clearance, strike_speed, aligned_deg]
seed: 12
