# Tests mirror the source tree. Multi-process tests run inside a private network namespace
# through scripts/netns-run (DESIGN.md §6).
add_subdirectory(core)
