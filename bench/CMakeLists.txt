# Google Benchmark fixtures per scene, both backends in one binary, plus the Highway roofline
# kernel (bench_roofline.cpp re-includes itself once per SIMD target, hence the include path).
# The image-writing benchmarks (bench_output.cpp) are a binary of their own, idvr_bench_output:
# writing EXR needs OpenEXR, and a library loaded into idvr_bench would count in the peak memory
# that its render benchmarks report (docs/performance.md). --as-needed keeps the libraries that
# idvr::common links for code a binary never calls out of it.
file(GLOB IDVR_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM IDVR_BENCH_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/bench_output.cpp)
if(IDVR_BENCH_SOURCES AND TARGET idvr_fast_impl)
  foreach(bench idvr_bench idvr_bench_output)
    if(bench STREQUAL "idvr_bench")
      add_executable(${bench} ${IDVR_BENCH_SOURCES})
    else()
      add_executable(${bench} ${CMAKE_CURRENT_SOURCE_DIR}/bench_output.cpp
                              ${CMAKE_CURRENT_SOURCE_DIR}/bench_scenes.cpp)
      target_link_libraries(${bench} PRIVATE benchmark::benchmark_main)
    endif()
    target_link_libraries(${bench} PRIVATE idvr::common idvr::reference_impl idvr::fast_impl
                                           benchmark::benchmark hwy::hwy)
    target_link_options(${bench} PRIVATE -Wl,--as-needed)
    target_include_directories(${bench} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_options(${bench} PRIVATE ${IDVR_WARNINGS})
    target_compile_definitions(${bench} PRIVATE IDVR_DATA_DIR="${IDVR_DATA_DIR}"
                                                IDVR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endforeach()
endif()
