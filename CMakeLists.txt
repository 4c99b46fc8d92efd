cmake_minimum_required(VERSION 3.18)
project(SkelFormer VERSION 0.1.0 LANGUAGES CXX)

option(SKELFORMER_BUILD_TESTS "Build the GoogleTest unit tests" ON)
option(SKELFORMER_BUILD_APPS "Build the skelformer CLI" ON)
option(SKELFORMER_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(SKELFORMER_WITH_CUDA "Expect a CUDA-enabled LibTorch (tests named *_CUDA then run)" OFF)
option(SKELFORMER_USE_PCH "Precompile torch/torch.h per target (much faster builds)" ON)
# The kernels of the network and the fits (sf_ik's fused attention, sf_runtime) are compiled for the build
# machine's CPU: with AVX2/FMA they run about twice as fast as with the x86-64 baseline. The project is built where
# it runs (README), so this is safe; turn it off for a portable binary.
option(SKELFORMER_NATIVE_KERNELS "compile the network and fit kernels with -march=native" ON)
option(SKELFORMER_FUZZ "Build the libFuzzer targets of the file parsers (clang; fuzz/, docs/fuzzing.md)" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(skelformer_helpers)
if(SKELFORMER_USE_PCH)
  sf_find_torch_free_files()
endif()

find_package(Torch REQUIRED)
# LibTorch's at::parallel_for is a header template: code that calls it runs in parallel only when it is itself
# compiled with OpenMP (LibTorch's parallel backend here). Without it the batch-parallel paths run serially.
find_package(OpenMP REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
# One Eigen memory ABI in every object of the program. By default the kernels compiled with -march=native
# (AVX-512: 64-byte blocks from Eigen's own offset allocator) and the rest (16 bytes: the system malloc) disagree,
# and inline Eigen functions of one name (aligned_malloc, the matrix-product kernels) exist in both kinds of object
# while the linker keeps one copy of each: a block could be taken by one scheme and loaded or freed by the other.
# Heap blocks are 64-byte aligned everywhere and fixed-size objects 16 (the x86-64 default); only the instruction
# sets differ.
add_compile_definitions(EIGEN_MAX_ALIGN_BYTES=64 EIGEN_MAX_STATIC_ALIGN_BYTES=16)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(OpenCV QUIET COMPONENTS core imgproc imgcodecs videoio calib3d)

if(SKELFORMER_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(SKELFORMER_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# Where the tests find ../shared/data (skipped with a message when it is absent).
set(SKELFORMER_SHARED_DATA "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH "Real data beside the project")

# Modules, lowest row first (see docs/architecture.md). Each folder declares its own target.
set(SF_MODULES core geometry keypoints camera triangulation body io runtime render detect fit ik train synth pipeline)
foreach(m ${SF_MODULES})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/skelformer/${m}/CMakeLists.txt)
    add_subdirectory(src/skelformer/${m})
  endif()
endforeach()

# The sanitized replay of the fuzz corpora (ctest fuzz_replay_*) needs a compiler with AddressSanitizer.
if(NOT DEFINED SKELFORMER_FUZZ_REPLAY)
  include(CheckCXXSourceCompiles)
  set(CMAKE_REQUIRED_FLAGS "-fsanitize=address,undefined")
  set(CMAKE_REQUIRED_LINK_OPTIONS "-fsanitize=address,undefined")
  check_cxx_source_compiles("int main() { return 0; }" SF_HAVE_ASAN)
  unset(CMAKE_REQUIRED_FLAGS)
  unset(CMAKE_REQUIRED_LINK_OPTIONS)
endif()
option(SKELFORMER_FUZZ_REPLAY "Replay the fuzz corpora through the sanitized parsers as tests" ${SF_HAVE_ASAN})
if(SKELFORMER_FUZZ OR (SKELFORMER_FUZZ_REPLAY AND SKELFORMER_BUILD_TESTS))
  add_subdirectory(fuzz)
endif()

if(SKELFORMER_BUILD_APPS)
  add_subdirectory(apps/cli)
endif()
if(SKELFORMER_BUILD_BENCHMARKS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/CMakeLists.txt)
  add_subdirectory(benchmarks)
endif()
