# CI sweep: two coarse skidpad points (10 and 11 m/s at R = 8.125 m), OpenFOAM only, 60 iterations.
# The tail mean is over the last 50 iterations at least (cfdsetup.results.ConvergenceCriteria.min_tail), so
# a shorter run averages its start-up transient: 10 iterations gave CDA -0.02 m2, 20 gave 0.24 on the
# 5/25/42 deg front wing (11 m/s; 10-iteration means -1.08, 1.55, then 0.98, 0.88, 0.84, 0.84 to 60).
# The mesh is the coarse preset made coarser still (0.7 m background cells, ~15k cells) so that CI
# meshes and runs both cases in ~10 s; the numbers prove the pipeline, not the aerodynamics.
#   csm sweep cases/sweep_ci.yaml -o runs/sweep_ci && csm run runs/sweep_ci --jobs 2 && csm collect runs/sweep_ci
name: sweep_ci
base: skidpad.yaml
overrides:
  mesh: {preset: coarse, background_cell_m: 0.7, aero_level: 2, feature_level: 1}
  solvers: [openfoam]
  openfoam: {iterations: 60, write_interval: 60, n_procs: 1}
points:
  grid:
    speed_m_s: [10.0, 11.0]
straight_reference: false       # 2 cases only (straight references are tested without OpenFOAM)
slurm:
  time_limit_min: 10
  ntasks: 1
