# Test helpers. Anything that sends LCM traffic runs inside a private network namespace made by
# scripts/netns-run (DESIGN.md section 6); the test programs themselves refuse to run outside
# one (attsim::requirePrivateNetworkNamespaceOrExit in core/network_namespace.hpp).
set(ATTSIM_NETNS_RUN ${PROJECT_SOURCE_DIR}/scripts/netns-run CACHE INTERNAL "netns-run script")

# attsim_add_netns_test(NAME <name> COMMAND <target-or-program> [args...]
#                       [TIMEOUT <s>] [LABELS <label>...] [ENVIRONMENT <VAR=value>...])
# Registers `scripts/netns-run -- <program> args...` with CTest. If the program is a target of
# this project its built path is used. Label "netns" is always added (ctest -L netns).
function(attsim_add_netns_test)
  cmake_parse_arguments(PARSE_ARGV 0 ARG "" "NAME;TIMEOUT" "COMMAND;LABELS;ENVIRONMENT")
  if(NOT ARG_NAME OR NOT ARG_COMMAND)
    message(FATAL_ERROR "attsim_add_netns_test: NAME and COMMAND are required")
  endif()
  list(POP_FRONT ARG_COMMAND program)
  if(TARGET ${program})
    set(program $<TARGET_FILE:${program}>)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  add_test(NAME ${ARG_NAME} COMMAND ${ATTSIM_NETNS_RUN} -- ${program} ${ARG_COMMAND})
  set_tests_properties(${ARG_NAME} PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "netns;${ARG_LABELS}")
  if(ARG_ENVIRONMENT)
    set_tests_properties(${ARG_NAME} PROPERTIES ENVIRONMENT "${ARG_ENVIRONMENT}")
  endif()
endfunction()
