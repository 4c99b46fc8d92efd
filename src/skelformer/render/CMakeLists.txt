# sf_render: CPU software rasteriser for previews (meshes, panels, 2D overlays, PNG via zlib).
sf_module_sources(SF_RENDER_SOURCES)
sf_add_library(NAME render SOURCES ${SF_RENDER_SOURCES} DEPS sf_core_torch sf_geometry sf_camera TORCH PRIVATE_DEPS ZLIB::ZLIB)
if(OpenCV_FOUND)
  # The tests decode the PNGs with OpenCV as an independent reader.
  sf_add_module_tests(MODULE render DEPS sf_render GTest::gmock ZLIB::ZLIB ${OpenCV_LIBS})
  if(TARGET render_test)
    target_compile_definitions(render_test PRIVATE SKELFORMER_TEST_WITH_OPENCV=1)
  endif()
else()
  sf_add_module_tests(MODULE render DEPS sf_render GTest::gmock ZLIB::ZLIB)
endif()
