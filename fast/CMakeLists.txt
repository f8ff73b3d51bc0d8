# idvr::fast_impl: SIMD (Highway, runtime dispatch), TBB tiles, Embree footprints
# (namespace idvr::fast). idvr::fast: the thin library with the public entry point.
file(GLOB IDVR_FAST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM IDVR_FAST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/entry_point.cpp)
if(NOT IDVR_FAST_SOURCES)
  message(WARNING "fast/ has no sources yet: the fast backend and idvr are not built")
  return()
endif()
add_library(idvr_fast_impl STATIC ${IDVR_FAST_SOURCES})
add_library(idvr::fast_impl ALIAS idvr_fast_impl)
target_include_directories(idvr_fast_impl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                          PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(idvr_fast_impl PUBLIC idvr::common PRIVATE hwy::hwy embree TBB::tbb)
target_compile_options(idvr_fast_impl PRIVATE ${IDVR_WARNINGS})
if(IDVR_SIMD_BEST_TARGET_ONLY)
  # Each Highway target compiles the kernels once more: under clang's fuzzer and sanitizer
  # instrumentation fast/kernels.cpp took 384 s for all of them, the fuzz build's longest pole.
  # So only the build machine's best x86 target (AVX3 where its CPU has the AVX-512 subsets
  # Highway's AVX3 needs, else AVX2) and the scalar baseline: these VMs do not all have AVX-512,
  # and without it an AVX3-only build would run the scalar kernels.
  set(idvr_best_simd AVX3)
  if(EXISTS /proc/cpuinfo)
    file(STRINGS /proc/cpuinfo idvr_cpu_flags REGEX "^flags" LIMIT_COUNT 1)
    foreach(flag avx512f avx512vl avx512dq avx512bw)
      if(NOT idvr_cpu_flags MATCHES " ${flag}( |$)")
        set(idvr_best_simd AVX2)
      endif()
    endforeach()
  endif()
  if(idvr_best_simd STREQUAL "AVX3")
    set(idvr_disabled_simd "HWY_SSSE3|HWY_SSE4|HWY_AVX2")
  else()
    set(idvr_disabled_simd "HWY_SSSE3|HWY_SSE4|HWY_AVX3|HWY_AVX3_DL")
  endif()
  message(STATUS "idvr: SIMD kernels for ${idvr_best_simd} and the scalar baseline only")
  target_compile_definitions(idvr_fast_impl PRIVATE "HWY_DISABLED_TARGETS=(${idvr_disabled_simd})")
endif()

add_library(idvr_fast STATIC entry_point.cpp)
add_library(idvr::fast ALIAS idvr_fast)
target_link_libraries(idvr_fast PUBLIC idvr::fast_impl)

# The walk's SIMD positions must round as the reference's scalar ones: no FMA contraction.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/walk_kernels.cpp
                            PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
