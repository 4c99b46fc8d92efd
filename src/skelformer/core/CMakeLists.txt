# sf_core: checks, logging/progress, files, npy/npz (no LibTorch).
sf_add_library(NAME core SOURCES log.cpp file_io.cpp npy.cpp blas_threads.cpp allocator.cpp
  DEPS fmt::fmt PRIVATE_DEPS spdlog::spdlog ZLIB::ZLIB ${CMAKE_DL_LIBS})
# sf_core_torch: npy <-> tensor and named shape checks.
sf_add_library(NAME core_torch SOURCES tensor_npy.cpp DEPS sf_core TORCH)

sf_add_test(NAME core_test SOURCES npy_test.cpp npz_array_stream_test.cpp quantile_histogram_test.cpp progress_test.cpp allocator_test.cpp DEPS sf_core_torch)
