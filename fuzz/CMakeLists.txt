# Fuzz targets of the file parsers (fuzz_target.h, docs/fuzzing.md).
#
# The parser sources below are compiled a second time, with the sanitizers, into sf_fuzz_parsers; the targets
# link those objects ahead of the ordinary module libraries, so the linker takes the instrumented parsers and
# the uninstrumented rest (LibTorch, the body model ...) from the libraries.
#   SKELFORMER_FUZZ=ON (clang): one libFuzzer executable per target, bin/fuzz_<target>, and the custom target
#     sf_fuzz_all that builds them; scripts/fuzz.sh runs them.
#   SKELFORMER_FUZZ_REPLAY=ON (default with the tests, when the compiler has AddressSanitizer): bin/sf_fuzz_replay
#     holds every target, and ctest fuzz_replay_<target> runs the committed corpus/<target> and
#     regressions/<target> inputs through it.
set(SF_FUZZ_PARSER_SOURCES
  core/npy.cpp core/file_io.cpp
  keypoints/keypoints2d.cpp keypoints/layout.cpp
  camera/camera.cpp
  io/calibration_io.cpp io/keypoints2d_io.cpp io/keypoints3d_io.cpp io/trc_io.cpp io/bvh_io.cpp io/motion_io.cpp
  io/body_model_io.cpp
  detect/tfjs_model.cpp detect/tfjs_attr.cpp
  ik/weights.cpp runtime/weights_file.cpp runtime/skelformer_options.cpp runtime/network.cpp
  runtime/attention_kernel.cpp)
list(TRANSFORM SF_FUZZ_PARSER_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/src/skelformer/)
file(GLOB SF_FUZZ_TARGET_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
list(REMOVE_ITEM SF_FUZZ_TARGET_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_support.cpp)
set(SF_FUZZ_LIBS sf_io sf_detect sf_ik)
set(SF_SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)

# mode: "fuzzer" (libFuzzer coverage) or "replay".
function(sf_fuzz_objects name mode)
  add_library(${name} OBJECT ${SF_FUZZ_PARSER_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_support.cpp)
  target_link_libraries(${name} PUBLIC ${SF_FUZZ_LIBS})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  # -g1: line tables for the sanitizers' stack traces, at a fraction of full debug info's compile time. The fuzzer
  # wants speed (-O1); the replay runs a few hundred small inputs, so it is compiled fastest (-O0).
  if(mode STREQUAL "fuzzer")
    target_compile_options(${name} PUBLIC ${SF_SANITIZE} -g1 -O1 -fsanitize=fuzzer-no-link)
  else()
    target_compile_options(${name} PUBLIC ${SF_SANITIZE} -g1 -O0)
  endif()
  if(SKELFORMER_USE_PCH)  # a sanitized torch/torch.h PCH for the parsers that include LibTorch
    target_precompile_headers(${name} PRIVATE <torch/torch.h>)
    sf_skip_pch_where_torch_free(${name})
  endif()
endfunction()

if(SKELFORMER_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SKELFORMER_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  sf_fuzz_objects(sf_fuzz_parsers_libfuzzer fuzzer)
  add_custom_target(sf_fuzz_all)
  foreach(src ${SF_FUZZ_TARGET_SOURCES})
    get_filename_component(t ${src} NAME_WE)
    add_executable(${t} ${src} ${CMAKE_CURRENT_SOURCE_DIR}/libfuzzer_main.cpp)
    target_link_libraries(${t} PRIVATE sf_fuzz_parsers_libfuzzer)
    if(SKELFORMER_USE_PCH)
      target_precompile_headers(${t} REUSE_FROM sf_fuzz_parsers_libfuzzer)
      sf_skip_pch_where_torch_free(${t})
    endif()
    target_link_options(${t} PRIVATE -fsanitize=fuzzer,address,undefined)
    add_dependencies(sf_fuzz_all ${t})
  endforeach()
endif()

if(SKELFORMER_FUZZ_REPLAY AND SKELFORMER_BUILD_TESTS)
  sf_fuzz_objects(sf_fuzz_parsers_replay replay)
  add_executable(sf_fuzz_replay ${SF_FUZZ_TARGET_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cpp)
  target_link_libraries(sf_fuzz_replay PRIVATE sf_fuzz_parsers_replay)
  if(SKELFORMER_USE_PCH)
    target_precompile_headers(sf_fuzz_replay REUSE_FROM sf_fuzz_parsers_replay)
    sf_skip_pch_where_torch_free(sf_fuzz_replay)
  endif()
  target_link_options(sf_fuzz_replay PRIVATE -fsanitize=address,undefined)
  # Leaks are not parser findings here (LibTorch keeps registries alive to exit); an allocation above 4 GiB is:
  # a header that claims 10^12 elements must be an error, not an allocation.
  set(SF_FUZZ_ENV "ASAN_OPTIONS=detect_leaks=0:allocator_may_return_null=0:max_allocation_size_mb=4096:abort_on_error=1"
                  "UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
  foreach(src ${SF_FUZZ_TARGET_SOURCES})
    get_filename_component(t ${src} NAME_WE)
    string(REGEX REPLACE "^fuzz_" "" t ${t})
    set(inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t})
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
      list(APPEND inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
    endif()
    add_test(NAME fuzz_replay_${t} COMMAND sf_fuzz_replay ${t} ${inputs})
    set_tests_properties(fuzz_replay_${t} PROPERTIES ENVIRONMENT "${SF_FUZZ_ENV}" TIMEOUT 300)
  endforeach()
endif()
