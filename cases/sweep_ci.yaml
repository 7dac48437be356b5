# CI sweep: two coarse skidpad points (10 and 11 m/s at R = 8.125 m), OpenFOAM only, 20 iterations
# (10 left the 10 m/s case's tail mean inside the start-up transient: CDA -0.02, 2026-12-23).
# The mesh is the coarse preset made coarser still (0.7 m background cells, ~15k cells) so that CI
# meshes and runs both cases in ~10 s; the numbers prove the pipeline, not the aerodynamics.
#   csm sweep cases/sweep_ci.yaml -o runs/sweep_ci && csm run runs/sweep_ci --jobs 2 && csm collect runs/sweep_ci
name: sweep_ci
base: skidpad.yaml
overrides:
  mesh: {preset: coarse, background_cell_m: 0.7, aero_level: 2, feature_level: 1}
  solvers: [openfoam]
  openfoam: {iterations: 20, write_interval: 20, n_procs: 1}
points:
  grid:
    speed_m_s: [10.0, 11.0]
straight_reference: false       # 2 cases only (straight references are tested without OpenFOAM)
slurm:
  time_limit_min: 10
  ntasks: 1
