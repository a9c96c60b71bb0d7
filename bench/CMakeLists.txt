# Micro-benchmarks (Google Benchmark), one executable per bench file. Add yours to the list.
set(ATTSIM_BENCHES
  dynamics_bench   # model steps per second: 0 wheels, 4 wheels, 4 wheels + gravity gradient
)
set(dynamics_bench_LIBS attsim_dynamics_model)

foreach(bench IN LISTS ATTSIM_BENCHES)
  add_executable(${bench} ${bench}.cpp)
  target_link_libraries(${bench} PRIVATE ${${bench}_LIBS} benchmark::benchmark attsim_warnings)
endforeach()
