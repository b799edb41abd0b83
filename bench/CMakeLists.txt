# Benchmarks: programs that print figures (never tests: timing never fails anything).
add_executable(bench_dem bench_dem.c)
target_link_libraries(bench_dem PRIVATE hopperflow_cli)
