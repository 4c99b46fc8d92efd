# sf_add_library(NAME <module> SOURCES ... [DEPS sf_x ...] [PRIVATE_DEPS ...] [TORCH])
#   Declares target sf_<module>. TORCH links LibTorch and OpenMP publicly and precompiles torch/torch.h.
# sf_add_test(NAME <name> SOURCES ... DEPS ... [TIMEOUT s] [NOPCH])
#   Declares a GoogleTest executable <name> registered with ctest (one ctest entry per TEST). Tests see
#   SKELFORMER_SHARED_DATA (../shared/data), SKELFORMER_SOURCE_DIR and SKELFORMER_BINARY_DIR as string macros.
# sf_add_module_tests(MODULE <m> DEPS ...)
#   One test executable <m>_test from every *_test.cpp in the calling folder.
function(sf_add_library)
  cmake_parse_arguments(A "TORCH" "NAME" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  set(t sf_${A_NAME})
  add_library(${t} STATIC ${A_SOURCES})
  target_include_directories(${t} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
  target_compile_options(${t} PRIVATE -Wall -Wextra -Wno-unused-parameter)
  target_link_libraries(${t} PUBLIC ${A_DEPS} PRIVATE ${A_PRIVATE_DEPS})
  if(A_TORCH)
    target_link_libraries(${t} PUBLIC ${TORCH_LIBRARIES} OpenMP::OpenMP_CXX)
    sf_torch_pch(${t})
  endif()
  add_library(skelformer::${A_NAME} ALIAS ${t})
endfunction()

# Finds the project's sources and headers that do not include LibTorch (torch/, ATen/ or c10/), directly or through
# the project's own headers, and keeps their absolute paths in the global property SF_TORCH_FREE_FILES. Such a
# source compiles without the torch/torch.h PCH (sf_skip_pch_where_torch_free): force-including that PCH adds
# 8-15 s to a source that does not use it. Conditional includes count as includes. The scan runs at configure time;
# a file whose includes change later keeps its old setting until the next configure, which costs build time only
# (every source that uses LibTorch includes it, so none depends on the PCH to compile).
function(sf_find_torch_free_files)
  file(GLOB_RECURSE files ${PROJECT_SOURCE_DIR}/src/*.h ${PROJECT_SOURCE_DIR}/src/*.cpp
       ${PROJECT_SOURCE_DIR}/apps/*.h ${PROJECT_SOURCE_DIR}/apps/*.cpp
       ${PROJECT_SOURCE_DIR}/benchmarks/*.h ${PROJECT_SOURCE_DIR}/benchmarks/*.cpp
       ${PROJECT_SOURCE_DIR}/fuzz/*.h ${PROJECT_SOURCE_DIR}/fuzz/*.cpp)
  set(torch)
  foreach(f ${files})
    string(MAKE_C_IDENTIFIER "${f}" key)
    set(deps_${key})
    get_filename_component(dir ${f} DIRECTORY)
    file(STRINGS ${f} lines REGEX "^[ \t]*#[ \t]*include[ \t]*[<\"]")
    foreach(line ${lines})
      string(REGEX REPLACE "^[ \t]*#[ \t]*include[ \t]*[<\"]([^>\"]+)[>\"].*" "\\1" inc "${line}")
      if(inc MATCHES "^(torch|ATen|c10)/")
        list(APPEND torch ${f})
        break()
      elseif(inc MATCHES "^skelformer/")
        list(APPEND deps_${key} ${PROJECT_SOURCE_DIR}/src/${inc})
      elseif(EXISTS ${dir}/${inc})
        list(APPEND deps_${key} ${dir}/${inc})
      endif()
    endforeach()
  endforeach()
  set(changed ON)
  while(changed)  # a file that includes a torch file is one
    set(changed OFF)
    foreach(f ${files})
      if(NOT f IN_LIST torch)
        string(MAKE_C_IDENTIFIER "${f}" key)
        foreach(d ${deps_${key}})
          if(d IN_LIST torch)
            list(APPEND torch ${f})
            set(changed ON)
            break()
          endif()
        endforeach()
      endif()
    endforeach()
  endwhile()
  set(free ${files})
  list(REMOVE_ITEM free ${torch})
  set_property(GLOBAL PROPERTY SF_TORCH_FREE_FILES ${free})
endfunction()

# Marks the sources of `target` that SF_TORCH_FREE_FILES lists as compiled without the target's PCH.
function(sf_skip_pch_where_torch_free target)
  get_property(free GLOBAL PROPERTY SF_TORCH_FREE_FILES)
  get_target_property(srcs ${target} SOURCES)
  get_target_property(dir ${target} SOURCE_DIR)
  foreach(s ${srcs})
    get_filename_component(abs ${s} ABSOLUTE BASE_DIR ${dir})
    if(abs IN_LIST free)
      set_source_files_properties(${s} TARGET_DIRECTORY ${target} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
    endif()
  endforeach()
endfunction()

# One precompiled torch/torch.h shared by every target (REUSE_FROM), built once per build tree, for the sources
# that include LibTorch.
function(sf_torch_pch target)
  if(NOT SKELFORMER_USE_PCH)
    return()
  endif()
  sf_skip_pch_where_torch_free(${target})
  if(NOT TARGET sf_torch_pch_host)
    # CONFIGURE writes only when the content changes: a rewritten host would rebuild the PCH and every target.
    file(CONFIGURE OUTPUT ${PROJECT_BINARY_DIR}/sf_torch_pch_host.cpp CONTENT "// host of the shared torch/torch.h PCH\n")
    add_library(sf_torch_pch_host OBJECT ${PROJECT_BINARY_DIR}/sf_torch_pch_host.cpp)
    target_link_libraries(sf_torch_pch_host PRIVATE ${TORCH_LIBRARIES} OpenMP::OpenMP_CXX)
    target_precompile_headers(sf_torch_pch_host PRIVATE <torch/torch.h>)
  endif()
  target_precompile_headers(${target} REUSE_FROM sf_torch_pch_host)
endfunction()

function(sf_add_test)
  if(NOT SKELFORMER_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(A "NOPCH" "NAME;TIMEOUT" "SOURCES;DEPS" ${ARGN})
  add_executable(${A_NAME} ${A_SOURCES})
  target_link_libraries(${A_NAME} PRIVATE ${A_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${A_NAME} PRIVATE
    SKELFORMER_SHARED_DATA="${SKELFORMER_SHARED_DATA}"
    SKELFORMER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SKELFORMER_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(NOT A_NOPCH)
    sf_torch_pch(${A_NAME})
  endif()
  if(NOT A_TIMEOUT)
    set(A_TIMEOUT 300)
  endif()
  gtest_discover_tests(${A_NAME} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${A_TIMEOUT})
endfunction()

function(sf_add_module_tests)
  cmake_parse_arguments(A "" "MODULE;TIMEOUT" "DEPS" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
  if(srcs)
    sf_add_test(NAME ${A_MODULE}_test SOURCES ${srcs} DEPS ${A_DEPS} TIMEOUT ${A_TIMEOUT})
  endif()
endfunction()

# Sources of a module: every .cpp in the folder except *_test.cpp.
function(sf_module_sources out)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  list(FILTER srcs EXCLUDE REGEX "_test\\.cpp$")
  set(${out} ${srcs} PARENT_SCOPE)
endfunction()
