# Benchmarks: programs that print figures (never tests: timing never fails anything).
add_executable(bench_dem bench_dem.c ${PROJECT_SOURCE_DIR}/app/cmd_bench.c)
target_include_directories(bench_dem PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/app)
target_link_libraries(bench_dem PRIVATE hopperflow_lib)
