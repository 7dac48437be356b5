# The skidpad of skidpad_srf.yaml with the wings unlayered on every preset (coarse's own default keeps
# them layered), so that coarse, medium and default differ only in cell size: the session-7 mesh study
# (docs/validation.md "Session 7").
name: skidpad_srf
operating_point: {radius_m: 8.125, speed_m_s: 11.0, direction: left}
vehicle: ../vehicles/ets_table1.yaml
mesh: {preset: coarse, aero_layers: false}
solvers: [openfoam]
openfoam: {formulation: srf, iterations: 1000}
