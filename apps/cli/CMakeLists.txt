# The skelformer executable: main.cpp plus one <command>.cpp per subcommand (each registers itself).
file(GLOB SF_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER SF_CLI_SOURCES EXCLUDE REGEX "_test\\.cpp$")
add_executable(skelformer ${SF_CLI_SOURCES})
target_compile_options(skelformer PRIVATE -Wall -Wextra -Wno-unused-parameter)
target_compile_definitions(skelformer PRIVATE SKELFORMER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Every module library that exists is linked; commands include what they use.
set(SF_CLI_LIBS)
foreach(m ${SF_MODULES})
  if(TARGET sf_${m} AND NOT m STREQUAL "testing")
    list(APPEND SF_CLI_LIBS sf_${m})
  endif()
endforeach()
target_link_libraries(skelformer PRIVATE ${SF_CLI_LIBS} sf_core_torch CLI11::CLI11)
sf_torch_pch(skelformer)

# The reduced robustness protocol (scripts/check_bench_accuracy.sh): the benchmark runs and its outputs are complete.
if(SKELFORMER_BUILD_TESTS)
  add_test(NAME bench_accuracy_reduced
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/check_bench_accuracy.sh $<TARGET_FILE:skelformer> ${SKELFORMER_SHARED_DATA})
  set_tests_properties(bench_accuracy_reduced PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()
# Exit codes and messages of usage errors and bad input (scripts/check_cli_exit_codes.sh).
if(SKELFORMER_BUILD_TESTS)
  add_test(NAME cli_exit_codes COMMAND ${PROJECT_SOURCE_DIR}/scripts/check_cli_exit_codes.sh $<TARGET_FILE:skelformer>)
  set_tests_properties(cli_exit_codes PROPERTIES TIMEOUT 120)
endif()
# Byte-identical outputs for the same input and options: triangulate, solve, detect, capture
# (scripts/check_determinism.sh).
if(SKELFORMER_BUILD_TESTS)
  add_test(NAME cli_determinism
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/check_determinism.sh $<TARGET_FILE:skelformer> ${SKELFORMER_SHARED_DATA}
            ${PROJECT_SOURCE_DIR}/models)
  set_tests_properties(cli_determinism PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()

# capture and train killed at random moments (SIGKILL, SIGTERM, SIGINT): nothing corrupt left, and the rerun or
# --resume gives the uninterrupted run's files (scripts/check_interruption.sh, docs/reliability.md).
if(SKELFORMER_BUILD_TESTS)
  add_test(NAME cli_interruption
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/check_interruption.sh $<TARGET_FILE:skelformer> ${SKELFORMER_SHARED_DATA}
            ${PROJECT_SOURCE_DIR}/models)
  set_tests_properties(cli_interruption PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()

# The synthetic studio from the CLI: synth, render --calib, detect --compare, regressor fit (scripts/check_synth.sh).
if(SKELFORMER_BUILD_TESTS)
  add_test(NAME synth_cli
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/check_synth.sh $<TARGET_FILE:skelformer> ${SKELFORMER_SHARED_DATA}
            ${PROJECT_SOURCE_DIR}/models)
  set_tests_properties(synth_cli PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()

# Every file-reading command on a corpus of broken inputs: exit 1 or 2, a message naming the file and the field,
# nothing left at the output path (scripts/check_bad_inputs.sh, docs/bad_inputs.md).
if(SKELFORMER_BUILD_TESTS)
  add_test(NAME cli_bad_inputs
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/check_bad_inputs.sh $<TARGET_FILE:skelformer> ${SKELFORMER_SHARED_DATA}
            ${PROJECT_SOURCE_DIR}/models)
  set_tests_properties(cli_bad_inputs PROPERTIES TIMEOUT 600)
endif()
