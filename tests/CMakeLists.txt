# One GoogleTest executable per test file, mirroring the library's stages:
# tests/<stage>/test_<module>.cpp -> test_<stage>_<module>.
find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB_RECURSE HEADFORGE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/test_*.cpp)
foreach(src ${HEADFORGE_TEST_SOURCES})
  get_filename_component(stage_dir ${src} DIRECTORY)
  get_filename_component(stage ${stage_dir} NAME)
  get_filename_component(name ${src} NAME_WE)
  set(target ${stage}_${name})
  add_executable(${target} ${src})
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(${target} PRIVATE ${HEADFORGE_WARNINGS})
  target_link_libraries(${target} PRIVATE headforge GTest::gtest_main ${HEADFORGE_TEST_EXTRA_LIBS})
  add_dependencies(${target} headforge_cli)
  gtest_discover_tests(${target} WORKING_DIRECTORY ${CMAKE_BINARY_DIR} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "HEADFORGE_CLI=$<TARGET_FILE:headforge_cli>")
endforeach()
