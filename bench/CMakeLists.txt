# One Google Benchmark program per bench/bench_*.cpp.
find_package(benchmark REQUIRED)
file(GLOB HEADFORGE_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${HEADFORGE_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE ${HEADFORGE_WARNINGS})
  target_link_libraries(${name} PRIVATE headforge benchmark::benchmark ${HEADFORGE_BENCH_EXTRA_LIBS})
endforeach()

# The scan-fit quality bar (scripts/bench_fit_quality.sh): a plain program.
add_executable(fit_quality ${CMAKE_CURRENT_SOURCE_DIR}/fit_quality.cpp)
target_compile_options(fit_quality PRIVATE ${HEADFORGE_WARNINGS})
target_link_libraries(fit_quality PRIVATE headforge)

# Facial landmark detection on simulated ICT scans (docs/detect.md): a plain program.
add_executable(detect_quality ${CMAKE_CURRENT_SOURCE_DIR}/detect_quality.cpp)
target_compile_options(detect_quality PRIVATE ${HEADFORGE_WARNINGS})
target_link_libraries(detect_quality PRIVATE headforge)
