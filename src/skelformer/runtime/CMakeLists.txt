# sf_runtime: `skelformer solve` without LibTorch (docs/runtime.md): the options and weights file of the skeletal
# transformer, its forward pass, the body's keypoint skinning, the root / shape / pose fits and the results files,
# on Eigen and OpenMP. It must never link LibTorch: the `skelformer` launcher links it so that solve starts in
# hundredths of a second (the runtime_links_no_libtorch test checks the launcher). sf_ik builds on its options and
# weights reader; the tests compare every step with the LibTorch implementation.
sf_module_sources(SF_RUNTIME_SOURCES)
sf_add_library(NAME runtime SOURCES ${SF_RUNTIME_SOURCES}
  DEPS sf_io_plain sf_keypoints sf_core
  PRIVATE_DEPS Eigen3::Eigen OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json)
target_link_libraries(sf_runtime PUBLIC OpenMP::OpenMP_CXX)
if(SKELFORMER_NATIVE_KERNELS)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native SKELFORMER_HAS_MARCH_NATIVE)
  if(SKELFORMER_HAS_MARCH_NATIVE)
    target_compile_options(sf_runtime PRIVATE -march=native -Wno-maybe-uninitialized)
  endif()
endif()
# The tests compare with the LibTorch network, fits and body (sf_ik, sf_fit, sf_io).
sf_add_module_tests(MODULE runtime TIMEOUT 300 DEPS sf_runtime sf_ik sf_fit sf_io)
