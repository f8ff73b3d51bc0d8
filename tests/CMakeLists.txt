# One GoogleTest executable per area (each subfolder but support/ and fuzz/), labelled with the
# area's name. Every test links both backends so it can compare them.
add_library(idvr_test_support STATIC)
file(GLOB IDVR_TEST_SUPPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
target_sources(idvr_test_support PRIVATE ${IDVR_TEST_SUPPORT_SOURCES})
# Tests reach backend internals as "reference/importance.hpp", "fast/...".
target_include_directories(idvr_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR})
target_link_libraries(idvr_test_support PUBLIC idvr::common idvr::reference_impl
                                               GTest::gtest nlohmann_json::nlohmann_json)
if(TARGET idvr_fast_impl)
  target_link_libraries(idvr_test_support PUBLIC idvr::fast_impl)
endif()
target_compile_definitions(idvr_test_support PUBLIC
  IDVR_DATA_DIR="${IDVR_DATA_DIR}"
  IDVR_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  IDVR_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}/output")

include(GoogleTest)
file(GLOB IDVR_TEST_AREAS LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
     ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(area IN LISTS IDVR_TEST_AREAS)
  if(NOT IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${area} OR area STREQUAL "support"
     OR area STREQUAL "fuzz" OR area STREQUAL "data")
    continue()
  endif()
  file(GLOB area_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/*.cpp)
  if(NOT area_sources)
    continue()
  endif()
  add_executable(idvr_test_${area} ${area_sources})
  target_link_libraries(idvr_test_${area} PRIVATE idvr_test_support GTest::gtest_main)
  target_compile_options(idvr_test_${area} PRIVATE ${IDVR_WARNINGS})
  gtest_discover_tests(idvr_test_${area} PROPERTIES LABELS ${area} DISCOVERY_TIMEOUT 60)
endforeach()

# The io tests write DICOM series and foreign voxel types with ITK itself, to read them back.
# These tests write and read image files with OpenImageIO directly, to check the bytes that
# idvr's image module writes and to make slice stacks.
foreach(area image io)
  if(TARGET idvr_test_${area})
    target_link_libraries(idvr_test_${area} PRIVATE PkgConfig::OIIO)
  endif()
endforeach()
if(TARGET idvr_test_io)
  target_include_directories(idvr_test_io SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
  target_link_libraries(idvr_test_io PRIVATE ${ITK_LIBRARIES} PNG::PNG)
  target_compile_definitions(idvr_test_io PRIVATE ${ITK_DEFINITIONS})
endif()

# The command-line programs, end to end (exit codes, no partial output files).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_tests.sh AND TARGET idvr AND TARGET idvr-reference)
  add_test(NAME cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_tests.sh
           $<TARGET_FILE:idvr> $<TARGET_FILE:idvr-reference> ${PROJECT_SOURCE_DIR} ${IDVR_DATA_DIR})
  set_tests_properties(cli PROPERTIES LABELS cli)
endif()

# bench/report.py's verdicts (the 95% intervals of the target ratios), with Python's unittest.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME bench_report
           COMMAND ${Python3_EXECUTABLE} -m unittest ${CMAKE_CURRENT_SOURCE_DIR}/bench/report_test.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(bench_report PROPERTIES LABELS bench ENVIRONMENT PYTHONDONTWRITEBYTECODE=1)
endif()

if(IDVR_FUZZ)
  add_subdirectory(fuzz)
endif()
