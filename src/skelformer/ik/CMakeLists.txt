# sf_ik: the skeletal transformer (paper Sec. 3.2-3.5): the network and its options, the canonical input frame,
# mirroring, the weights files, and inference (`skelformer solve`: the network, then sf_fit's fits).
# Training, pose data and evaluation are in sf_train.
sf_module_sources(SF_IK_SOURCES)
sf_add_library(NAME ik SOURCES ${SF_IK_SOURCES}
  DEPS sf_runtime sf_fit sf_core_torch sf_geometry sf_keypoints sf_body
  PRIVATE_DEPS nlohmann_json::nlohmann_json Eigen3::Eigen TORCH)
sf_add_module_tests(MODULE ik TIMEOUT 300 DEPS sf_ik)
# The fused attention kernel (Eigen) is compiled for the build machine's CPU (SKELFORMER_NATIVE_KERNELS).
if(SKELFORMER_NATIVE_KERNELS)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native SKELFORMER_HAS_MARCH_NATIVE)
  if(SKELFORMER_HAS_MARCH_NATIVE)
    set_source_files_properties(fused_attention.cpp PROPERTIES COMPILE_OPTIONS "-march=native;-Wno-maybe-uninitialized"
                                SKIP_PRECOMPILE_HEADERS ON)
  endif()
endif()
