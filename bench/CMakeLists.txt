# Google Benchmark fixtures per scene, both backends in one binary, plus the Highway roofline
# kernel (bench_roofline.cpp re-includes itself once per SIMD target, hence the include path).
file(GLOB IDVR_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(IDVR_BENCH_SOURCES AND TARGET idvr_fast_impl)
  add_executable(idvr_bench ${IDVR_BENCH_SOURCES})
  target_link_libraries(idvr_bench PRIVATE idvr::common idvr::reference_impl idvr::fast_impl
                                           benchmark::benchmark hwy::hwy)
  target_include_directories(idvr_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(idvr_bench PRIVATE ${IDVR_WARNINGS})
  target_compile_definitions(idvr_bench PRIVATE IDVR_DATA_DIR="${IDVR_DATA_DIR}"
                                                IDVR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
