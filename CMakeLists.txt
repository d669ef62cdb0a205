cmake_minimum_required(VERSION 3.20)
# C is enabled because ITK's HDF5 module needs it at configure time.
project(headforge VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HEADFORGE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(HEADFORGE_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(HEADFORGE_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(HEADFORGE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

if(HEADFORGE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

include(cmake/Dependencies.cmake)

# Warnings apply to the project's own targets only (not to third-party headers,
# which are included as SYSTEM by their imported targets).
set(HEADFORGE_WARNINGS -Wall -Wextra)

# ---- library: every .cpp under src/headforge, one folder per pipeline stage ----
file(GLOB_RECURSE HEADFORGE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/headforge/*.cpp)
# The one CGAL translation unit gets CGAL's compile flags alone, so that the
# rest of the library is compiled without them.
set(HEADFORGE_CGAL_SOURCES ${CMAKE_SOURCE_DIR}/src/headforge/generic/zone_remesh.cpp)
list(REMOVE_ITEM HEADFORGE_SOURCES ${HEADFORGE_CGAL_SOURCES})
add_library(headforge_cgal OBJECT ${HEADFORGE_CGAL_SOURCES})
target_include_directories(headforge_cgal PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_compile_options(headforge_cgal PRIVATE ${HEADFORGE_WARNINGS})
target_link_libraries(headforge_cgal PRIVATE Eigen3::Eigen CGAL::CGAL)
# The one dlib translation unit likewise gets dlib's usage requirements alone.
set(HEADFORGE_DLIB_SOURCES ${CMAKE_SOURCE_DIR}/src/headforge/detect/face_landmarks.cpp)
list(REMOVE_ITEM HEADFORGE_SOURCES ${HEADFORGE_DLIB_SOURCES})
add_library(headforge_dlib OBJECT ${HEADFORGE_DLIB_SOURCES})
target_include_directories(headforge_dlib PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_compile_options(headforge_dlib PRIVATE ${HEADFORGE_WARNINGS})
target_link_libraries(headforge_dlib PRIVATE Eigen3::Eigen nanoflann::nanoflann dlib::dlib)
add_library(headforge STATIC ${HEADFORGE_SOURCES} $<TARGET_OBJECTS:headforge_cgal> $<TARGET_OBJECTS:headforge_dlib>)
target_include_directories(headforge PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_compile_options(headforge PRIVATE ${HEADFORGE_WARNINGS})
target_compile_definitions(headforge PUBLIC HEADFORGE_VERSION="${PROJECT_VERSION}")
target_link_libraries(headforge PUBLIC ${HEADFORGE_DEPS})
# CGAL's link dependencies (GMP, MPFR) without its compile flags.
find_library(HEADFORGE_GMPXX_LIBRARY gmpxx REQUIRED)
find_library(HEADFORGE_GMP_LIBRARY gmp REQUIRED)
find_library(HEADFORGE_MPFR_LIBRARY mpfr REQUIRED)
target_link_libraries(headforge PRIVATE ${HEADFORGE_GMPXX_LIBRARY} ${HEADFORGE_MPFR_LIBRARY} ${HEADFORGE_GMP_LIBRARY})
# The source tree's absolute path is compiled into this one file (core/build_paths.h),
# so that no other object depends on where the tree was checked out.
set_source_files_properties(${CMAKE_SOURCE_DIR}/src/headforge/core/build_paths.cpp PROPERTIES
  COMPILE_DEFINITIONS "HEADFORGE_SOURCE_DIR=\"${CMAKE_SOURCE_DIR}\"")

# ---- command-line program ----
file(GLOB HEADFORGE_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/apps/cli/*.cpp)
add_executable(headforge_cli ${HEADFORGE_CLI_SOURCES})
set_target_properties(headforge_cli PROPERTIES OUTPUT_NAME headforge)
target_compile_options(headforge_cli PRIVATE ${HEADFORGE_WARNINGS})
target_link_libraries(headforge_cli PRIVATE headforge CLI11::CLI11)

if(HEADFORGE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HEADFORGE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(HEADFORGE_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
