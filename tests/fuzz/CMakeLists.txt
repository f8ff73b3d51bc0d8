# libFuzzer targets (IDVR_FUZZ=ON, clang only). The libraries are instrumented with
# fuzzer-no-link so that coverage reaches into the parsers; the executables get the fuzzer
# runtime. scripts/fuzz.sh configures, builds and runs them.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "IDVR_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++-14)")
endif()

set(IDVR_FUZZ_TARGETS scene raw image_stack preset mesh nhdr render differential)
foreach(target IN LISTS IDVR_FUZZ_TARGETS)
  add_executable(idvr_fuzz_${target} fuzz_${target}.cpp)
  target_include_directories(idvr_fuzz_${target} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(idvr_fuzz_${target} PRIVATE idvr::common idvr::reference_impl)
  if(TARGET idvr_fast_impl)
    target_link_libraries(idvr_fuzz_${target} PRIVATE idvr::fast_impl)
  endif()
  target_compile_options(idvr_fuzz_${target} PRIVATE ${IDVR_WARNINGS} -fsanitize=fuzzer)
  target_link_options(idvr_fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
