# Two executables (docs/architecture.md, "Executables"):
#   skelformer-libtorch  every command: main.cpp plus one <command>.cpp per subcommand (each registers itself);
#   skelformer           the entry point users call, without LibTorch: it runs `solve` itself where the request
#                        allows (sf_runtime) and hands everything else to skelformer-libtorch (launcher.cpp).
# sf_cli_plain holds what both need and what must not pull LibTorch into the launcher: the solve and fit flags,
# argument parsing and the LibTorch-free solve.
set(SF_CLI_PLAIN_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/fit_flags.cpp ${CMAKE_CURRENT_SOURCE_DIR}/solve_flags.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/command.cpp)
add_library(sf_cli_plain STATIC ${SF_CLI_PLAIN_SOURCES})
target_include_directories(sf_cli_plain PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(sf_cli_plain PRIVATE -Wall -Wextra -Wno-unused-parameter)
# The build's copy of the default body (written below), for a LibTorch-free solve before any command has cached it.
set(SF_BUILT_BODY_DIR ${PROJECT_BINARY_DIR}/default_body)
target_compile_definitions(sf_cli_plain PRIVATE SKELFORMER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           SKELFORMER_BUILT_BODY_DIR="${SF_BUILT_BODY_DIR}")
target_link_libraries(sf_cli_plain PUBLIC sf_runtime sf_io_plain sf_core CLI11::CLI11)

file(GLOB SF_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER SF_CLI_SOURCES EXCLUDE REGEX "_test\\.cpp$")
list(REMOVE_ITEM SF_CLI_SOURCES ${SF_CLI_PLAIN_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/launcher.cpp)
add_executable(skelformer_libtorch ${SF_CLI_SOURCES})
set_target_properties(skelformer_libtorch PROPERTIES OUTPUT_NAME skelformer-libtorch)
target_compile_options(skelformer_libtorch PRIVATE -Wall -Wextra -Wno-unused-parameter)
target_compile_definitions(skelformer_libtorch PRIVATE SKELFORMER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Every module library that exists is linked; commands include what they use.
set(SF_CLI_LIBS)
foreach(m ${SF_MODULES})
  if(TARGET sf_${m})
    list(APPEND SF_CLI_LIBS sf_${m})
  endif()
endforeach()
target_link_libraries(skelformer_libtorch PRIVATE ${SF_CLI_LIBS} sf_cli_plain sf_core_torch CLI11::CLI11)
sf_torch_pch(skelformer_libtorch)

add_executable(skelformer launcher.cpp)
target_compile_options(skelformer PRIVATE -Wall -Wextra -Wno-unused-parameter)
target_link_libraries(skelformer PRIVATE sf_cli_plain)
add_dependencies(skelformer skelformer_libtorch)  # the launcher hands most commands to it

# The default body generated once per build (the generator needs LibTorch; ~3.5 s) into the build tree, named by
# its key (io/body_arrays.h), so it is made again only when the generator's sources change. The launcher's solve
# reads it when the user's cache has no copy yet (solve_flags.cpp).
set(SF_BUILT_BODY ${SF_BUILT_BODY_DIR}/default_body-${SF_DEFAULT_BODY_KEY}-v1.npz)
add_custom_command(OUTPUT ${SF_BUILT_BODY}
  COMMAND ${CMAKE_COMMAND} -E env SKELFORMER_CACHE=${SF_BUILT_BODY_DIR} $<TARGET_FILE:skelformer_libtorch> body info
          > /dev/null
  COMMENT "Generating the default body into ${SF_BUILT_BODY_DIR}")
add_custom_target(default_body_file ALL DEPENDS ${SF_BUILT_BODY})
add_dependencies(default_body_file skelformer_libtorch)

# sf_cli_test(<name> <script> TIMEOUT <s> COST <s> [ARGS ...]): a ctest that runs scripts/<script> on the skelformer
# binary (exit 77 = skipped, e.g. without ../shared/data). COST is the test's measured run time in seconds: ctest
# starts the costliest tests first, so a fresh build (no timing history yet) does not end with one long test
# running alone.
function(sf_cli_test name script)
  cmake_parse_arguments(A "" "TIMEOUT;COST" "ARGS" ${ARGN})
  add_test(NAME ${name} COMMAND ${PROJECT_SOURCE_DIR}/scripts/${script} $<TARGET_FILE:skelformer> ${A_ARGS})
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT ${A_TIMEOUT} COST ${A_COST})
endfunction()

if(SKELFORMER_BUILD_TESTS)
  set(data ${SKELFORMER_SHARED_DATA})
  set(models ${PROJECT_SOURCE_DIR}/models)
  # Every file-reading command on a corpus of broken inputs: exit 1 or 2, a message naming the file and the field,
  # nothing left at the output path (docs/bad_inputs.md).
  sf_cli_test(cli_bad_inputs check_bad_inputs.sh TIMEOUT 600 COST 100 ARGS ${data} ${models})
  # The reduced robustness protocol: the benchmark runs and its outputs are complete.
  sf_cli_test(bench_accuracy_reduced check_bench_accuracy.sh TIMEOUT 600 COST 55 ARGS ${data})
  # capture and train killed at random moments (SIGKILL, SIGTERM, SIGINT): nothing corrupt left, and the rerun or
  # --resume gives the uninterrupted run's files (docs/reliability.md).
  sf_cli_test(cli_interruption check_interruption.sh TIMEOUT 300 COST 40 ARGS ${data} ${models})
  # The synthetic studio from the CLI: synth, render --calib, detect --compare, regressor fit.
  sf_cli_test(synth_cli check_synth.sh TIMEOUT 600 COST 32 ARGS ${data} ${models})
  # Byte-identical outputs for the same input and options: triangulate, solve, detect, capture.
  sf_cli_test(cli_determinism check_determinism.sh TIMEOUT 300 COST 12 ARGS ${data} ${models})
  # solve without LibTorch: the launcher links none, and its answers equal the LibTorch path's (docs/runtime.md).
  sf_cli_test(solve_runtime check_solve_runtime.sh TIMEOUT 300 COST 10 ARGS ${data})
  # Exit codes and messages of usage errors and bad input.
  sf_cli_test(cli_exit_codes check_cli_exit_codes.sh TIMEOUT 120 COST 6)
endif()
