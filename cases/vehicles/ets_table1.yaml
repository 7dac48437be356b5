# Car built on the CSM paper's Table 1 (Formule ETS): CG_x, wheelbase, track, wheel radius and
# roll sensitivity are the paper's. The paper leaves mass and aero blank: the values marked
# "FSAE value" are sensible Formula Student numbers chosen by csm, not the paper's.
# Full anti-Ackermann (-100 %), as the paper's Table 2 implies (inside 10.02 deg < outside 11.45 deg).
name: ets_table1
mass_kg: 280.0                    # FSAE value: ~205 kg car + 75 kg driver
front_weight_fraction: 0.4879     # CG_x, Table 1
cg_height_m: 0.28                 # FSAE value
wheelbase_m: 1.525                # W_B, Table 1
track_front_m: 1.123              # W_T, Table 1
track_rear_m: 1.123               # W_T, Table 1
loaded_radius_m: 0.2032           # W_R, Table 1
roll_sensitivity_deg_per_g: 0.7   # Table 1
roll_stiffness_front_fraction: 0.5  # FSAE value
ackermann_pct: -100.0             # full anti-Ackermann (Table 2)
lateral_accel_cap_g: 2.0          # on-track measured cap of the paper
max_power_w: 60000.0              # FSAE value (about 80 hp at the wheels)
aero:                             # FSAE values (a mid-downforce wing package), not measured. csm's demo CFD
                                  # car (cfdsetup/democar.py) makes CLA 1.9-2.3 m2, balance 0.43-0.45 (skidpad,
                                  # coarse to default; docs/validation.md): feed CFD back with an aeromap (docs/aero_coupling.md)
                                  # rather than reading these as the demo car's.
  cla_m2: 3.2
  cda_m2: 1.3
  balance_front: 0.45
  reference_area_m2: 1.0
  reference_length_m: 1.525
  air_density_kg_m3: 1.225
tyre:
  file: ../tyres/csm_fsae_16x7.5-10.tir
  friction_scale: 0.62            # belt -> road friction (reported separately, folklore 0.6-0.7)
# Lap simulator (vehdyn.lapsim). A combustion car, because Formule ETS ran a restricted 600 cc
# four-cylinder (Honda CBR600-type) and max_power_w above (~60 kW at the wheels) is that class:
# FSAE values, not the paper's. Torque with the 20 mm restrictor: ~58 N·m peak, ~64 kW at the crank.
powertrain:
  type: combustion
  torque_curve:
    rpm:        [3000.0, 4000.0, 5000.0, 6000.0, 7000.0, 8000.0, 9000.0, 10000.0, 11000.0, 12000.0, 12500.0]
    torque_n_m: [36.0,   41.0,   46.0,   51.0,   55.0,   57.5,   58.0,   57.5,    55.0,    50.0,    47.0]
  primary_ratio: 2.111            # 76/36, CBR600 primary reduction
  gear_ratios: [2.750, 2.000, 1.667, 1.444, 1.304, 1.208]   # CBR600 gearbox
  final_drive: 3.0                # 36/12 sprockets: ~15 m/s at the limiter in 1st, ~35 m/s in 6th
  efficiency: 0.90                # gearbox + chain
  shift_time_s: 0.07              # electro-pneumatic shifter, no drive during the upshift
  rev_limit_rpm: 12500.0
  driven_axle: rear
  differential: limited_slip
brakes:
  bias_front: 0.62                # typical FSAE front bias; no system limit (the tyres limit)
