# Validation (issue 7, CSM paper Table 3): a large-radius turn, R = 250 m at 20 m/s (0.163 G),
# against the straight-line case at 20 m/s (write that one with `csm case ... --straight`).
name: r250
operating_point: {radius_m: 250.0, speed_m_s: 20.0, direction: left}
vehicle: ../vehicles/ets_table1.yaml
mesh: {preset: coarse}
solvers: [openfoam]
# 600 iterations: at coarse the turn's rear wing is still falling at 300 (docs/validation.md, session 17)
openfoam: {formulation: srf, iterations: 600}
