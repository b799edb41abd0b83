# Sourced by the cli tests (not a test itself: the test glob is test_*.sh). The small
# fluidised bed of test_run_fluidised_bed.sh, which test_run_hertz.sh and test_run_psd.sh run
# with another contact law or sizes: 1200 particles of 0.1 mm sand in air, a thin column of
# 8 x 1 gas cells and 4 cells of packed bed, held at U = 0.025 m/s (1.16 times the model's
# U_mf at the packed voidage, where the bed floats quietly), about 20 s.
# fluidised_bed_base: the case, the particles and the walls (also for the bad-input runs);
# small_fluidised_bed: the base with the column, the velocity and the stage time.
fluidised_bed_base=(--set case.type=fluidised_bed --set particles.diameter=1e-4
                    --set particles.density=2650 --set particles.max_overlap=0.02
                    --set run.dt_fraction=0.05 --set walls.friction=0 --set output.plots=no
                    --threads 1)
small_fluidised_bed=("${fluidised_bed_base[@]}" --set box.lo=0,0,0
                     --set box.hi=0.00256,0.00032,0.00128 --set gas.superficial_velocity=0.025
                     --set fluidised_bed.stage_time=0.15)
