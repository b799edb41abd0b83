# Benchmarks: programs that print figures (never tests: timing never fails anything).
add_executable(bench_dem bench_dem.c)
target_link_libraries(bench_dem PRIVATE hopperflow_cli)
# The gas alone on a box grid, on one rank or split over mpirun's (docs/architecture.md).
add_executable(bench_gas_grid bench_gas_grid.c)
target_link_libraries(bench_gas_grid PRIVATE hopperflow_lib)
target_include_directories(bench_gas_grid PRIVATE ${PROJECT_SOURCE_DIR}/src)
