# sf_io: every file format (calibration, 2D/3D keypoints, body-model npz, AMASS npz, BVH, TRC, video ...).
# Several people add readers here: each format is its own <format>_io.{h,cpp} with <format>_io_test.cpp.
sf_module_sources(SF_IO_SOURCES)
# sf_io_plain: the readers that need no LibTorch (3D keypoints, the default body's cache file as plain arrays), for
# the LibTorch-free `solve` (sf_runtime); sf_io builds on them.
set(SF_IO_PLAIN_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/keypoints3d_io.cpp ${CMAKE_CURRENT_SOURCE_DIR}/body_arrays.cpp)
list(REMOVE_ITEM SF_IO_SOURCES ${SF_IO_PLAIN_SOURCES})
sf_add_library(NAME io_plain SOURCES ${SF_IO_PLAIN_SOURCES} DEPS sf_core sf_keypoints)
set(SF_IO_DEPS sf_io_plain sf_core_torch sf_geometry sf_keypoints sf_camera sf_triangulation sf_body)
if(OpenCV_FOUND)
  list(APPEND SF_IO_DEPS ${OpenCV_LIBS})
endif()
# yaml-cpp checks OpenCV FileStorage YAML before OpenCV parses it (calibration_io.cpp: OpenCV's reader can hang).
find_package(yaml-cpp QUIET)
if(TARGET yaml-cpp)
  list(APPEND SF_IO_DEPS yaml-cpp)
  set(SF_IO_YAML_CPP 1)
else()
  set(SF_IO_YAML_CPP 0)
  message(STATUS "yaml-cpp not found: malformed OpenCV YAML calibrations reach OpenCV unchecked (scripts/setup.sh installs it)")
endif()
find_package(tomlplusplus QUIET)
if(TARGET tomlplusplus::tomlplusplus)
  list(APPEND SF_IO_DEPS tomlplusplus::tomlplusplus)
endif()
sf_add_library(NAME io SOURCES ${SF_IO_SOURCES} DEPS ${SF_IO_DEPS} nlohmann_json::nlohmann_json TORCH)
# The default body cache's key (default_body_cache.h): a hash of the generator's sources (the body module) and of
# the cache reader; CMake reconfigures when one of them changes, so the key follows every edit.
file(GLOB SF_BODY_GENERATOR_SOURCES ${PROJECT_SOURCE_DIR}/src/skelformer/body/*.cpp ${PROJECT_SOURCE_DIR}/src/skelformer/body/*.h)
list(FILTER SF_BODY_GENERATOR_SOURCES EXCLUDE REGEX "_test\\.cpp$|test_bodies\\.h$")
list(APPEND SF_BODY_GENERATOR_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/default_body_cache.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/body_arrays.cpp)
list(SORT SF_BODY_GENERATOR_SOURCES)
set(SF_BODY_GENERATOR_HASHES "")
foreach(f ${SF_BODY_GENERATOR_SOURCES})
  file(SHA256 ${f} h)
  string(APPEND SF_BODY_GENERATOR_HASHES ${h})
endforeach()
string(SHA256 SF_DEFAULT_BODY_KEY "${SF_BODY_GENERATOR_HASHES}")
string(SUBSTRING ${SF_DEFAULT_BODY_KEY} 0 16 SF_DEFAULT_BODY_KEY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${SF_BODY_GENERATOR_SOURCES})
set_source_files_properties(body_arrays.cpp PROPERTIES COMPILE_DEFINITIONS SF_DEFAULT_BODY_KEY="${SF_DEFAULT_BODY_KEY}")
set(SF_DEFAULT_BODY_KEY ${SF_DEFAULT_BODY_KEY} PARENT_SCOPE)  # apps/cli writes the build's copy of the body
target_compile_definitions(sf_io PUBLIC SKELFORMER_HAVE_YAML_CPP=${SF_IO_YAML_CPP})
# One test executable per format keeps one reader's broken test from blocking the others.
file(GLOB SF_IO_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(t ${SF_IO_TESTS})
  get_filename_component(n ${t} NAME_WE)
  sf_add_test(NAME io_${n} SOURCES ${t} DEPS sf_io)
endforeach()

# Exports checked in other tools. tinygltf (Debian libtinygltf-dev) reads the glb back in io_motion_gltf_test;
# without it that test skips. write_export_samples writes a BVH, a glb and the expected joints once (fixture), then
# the Khronos glTF-Validator (scripts/validate_gltf.js, tools/node_modules) and Blender (scripts/
# blender_import_check.py) open them; each skips (exit 77) when its tool is not installed.
find_package(TinyGLTF CONFIG QUIET)
if(TARGET io_motion_gltf_test AND TARGET TinyGLTF::TinyGLTF)
  target_link_libraries(io_motion_gltf_test PRIVATE TinyGLTF::TinyGLTF)
  target_compile_definitions(io_motion_gltf_test PRIVATE SKELFORMER_HAVE_TINYGLTF=1)
elseif(TARGET io_motion_gltf_test)
  message(STATUS "tinygltf not found: io_motion_gltf_test skips the read-back checks (scripts/setup.sh installs it)")
endif()
if(SKELFORMER_BUILD_TESTS)
  add_executable(write_export_samples export_checks/write_export_samples.cpp)
  target_link_libraries(write_export_samples PRIVATE sf_io)
  sf_torch_pch(write_export_samples)
  set(SF_EXPORT_SAMPLES ${PROJECT_BINARY_DIR}/export_samples)
  add_test(NAME export_samples_write COMMAND write_export_samples ${SF_EXPORT_SAMPLES})
  set_tests_properties(export_samples_write PROPERTIES FIXTURES_SETUP export_samples TIMEOUT 300)
  add_test(NAME export_gltf_validator COMMAND sh -c
    "command -v node >/dev/null 2>&1 || { echo 'SKIP: node is not installed (scripts/setup.sh installs nodejs)'; exit 77; }; exec node \"$0\" --strict \"$1\""
    ${PROJECT_SOURCE_DIR}/scripts/validate_gltf.js ${SF_EXPORT_SAMPLES}/motion.glb)
  set_tests_properties(export_gltf_validator PROPERTIES FIXTURES_REQUIRED export_samples SKIP_RETURN_CODE 77 TIMEOUT 120)
  add_test(NAME export_blender_import COMMAND sh -c
    "command -v blender >/dev/null 2>&1 || { echo 'SKIP: blender is not installed (scripts/setup.sh installs it unless --no-blender)'; exit 77; }; exec blender -b --factory-startup --python-exit-code 1 --python \"$0\" -- \"$1\" \"$2\" \"$3\""
    ${PROJECT_SOURCE_DIR}/scripts/blender_import_check.py ${SF_EXPORT_SAMPLES}/motion.bvh ${SF_EXPORT_SAMPLES}/motion.glb
    ${SF_EXPORT_SAMPLES}/expected.json)
  set_tests_properties(export_blender_import PROPERTIES FIXTURES_REQUIRED export_samples SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()
