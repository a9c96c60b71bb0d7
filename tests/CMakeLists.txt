# Tests mirror the source tree. Multi-process tests run inside a private network namespace
# through scripts/netns-run (DESIGN.md §6).
add_subdirectory(core)
add_subdirectory(sensors)
add_subdirectory(dynamics)
add_subdirectory(lcmtypes)
add_subdirectory(controller)
add_subdirectory(integration)
add_subdirectory(tools)
add_subdirectory(logger)
add_subdirectory(view)
add_subdirectory(report)
add_subdirectory(faults)
add_subdirectory(in_process)  # attsim run --in-process (owner: perf)

