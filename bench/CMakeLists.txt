# Micro-benchmarks (Google Benchmark), one executable per bench file. Add yours to the list.
set(ATTSIM_BENCHES
  dynamics_bench   # model steps per second: 0 wheels, 4 wheels, 4 wheels + gravity gradient
)
set(dynamics_bench_LIBS attsim_dynamics_model)

foreach(bench IN LISTS ATTSIM_BENCHES)
  add_executable(${bench} ${bench}.cpp)
  target_link_libraries(${bench} PRIVATE ${${bench}_LIBS} benchmark::benchmark attsim_warnings)
endforeach()

# Plain programs (no Google Benchmark): bench/run drives them.
add_executable(in_process_bench in_process_bench.cpp)  # in-process real-time factor
target_link_libraries(in_process_bench PRIVATE attsim_in_process attsim_scenario attsim_warnings)
add_executable(lcm_floor_bench lcm_floor_bench.cpp)  # LCM ping-pong latency and pub-sub rate
target_link_libraries(lcm_floor_bench PRIVATE PkgConfig::LCM attsim_warnings)
add_executable(timer_floor_bench timer_floor_bench.cpp)  # absolute-deadline sleep lateness, steal
target_link_libraries(timer_floor_bench PRIVATE attsim_warnings)
