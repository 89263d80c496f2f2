# Written by `winchsim tune --budget 400 --seed 1` on the tuning scenarios
# (tune-lissajous, tune-steps, tune-recovery; ideal plant, winch plant, sensor effects), never on the
# reported ones. Same budget for every law. Rig: config/paper.yaml
controllers:
  do-nftsmc:
    alpha: 4.26266
    beta: 3.30377
    gamma: 0.5
    p: 7
    q: 5
    k_switch_mps2: 1.74201
    boundary_layer: 0.00026998
    k_linear_per_s2: 2.80899
    rho_kg_per_s: 21.4154
  nftsmc:
    alpha: 0.989126
    beta: 14.0924
    gamma: 0.5
    p: 7
    q: 5
    k_switch_mps2: 0.0119667
    boundary_layer: 0.00220297
    k_linear_per_s2: 1440.1
  paper:
    alpha: 0.415544
    beta: 5.05848
    gamma: 0.5
    p: 7
    q: 5
    k_switch_mps2: 20
    boundary_layer: 0.0253618
    xi_floor_mps: 0.001
    rho_kg_per_s: 2.91448
  ftsmc:
    a_per_s: 1.62505
    b: 2.20377
    p: 7
    q: 5
    k_switch_mps2: 2.2735
    boundary_layer: 0.598016
    k_linear_per_s: 44.0335
    e_floor_m: 0.0001
  pd:
    kp_per_s2: 357.676
    kd_per_s: 72.3758
