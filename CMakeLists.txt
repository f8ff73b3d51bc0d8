cmake_minimum_required(VERSION 3.25)
# C is needed by ITK's configuration, which runs an HDF5 check in C.
project(idvr VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(IDVR_BACKEND "fast" CACHE STRING "Backend that the idvr::backend alias (and idvr::render) follows")
set_property(CACHE IDVR_BACKEND PROPERTY STRINGS fast reference)
option(IDVR_BUILD_TESTS "Build the GoogleTest suites" ON)
option(IDVR_BUILD_BENCHMARKS "Build the Google Benchmark suite" ON)
option(IDVR_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(IDVR_TSAN "Build with ThreadSanitizer" OFF)
option(IDVR_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; see scripts/fuzz.sh)" OFF)
option(IDVR_SIMD_BEST_TARGET_ONLY
       "Compile the SIMD kernels for the build machine's best target (AVX-512 or AVX2) and the \
scalar baseline only (a faster build; scripts/fuzz.sh)" OFF)
set(IDVR_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder of the real volumes that tests and examples read")

if(IDVR_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(IDVR_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

# GCC 12.2 at -O2 deletes double(float(x)) round trips in SLP-vectorised loops (seen here: a
# loop of a[i].x = double(float(a[i].x)) compiles to a bare ret), which would break rounding
# that the backends rely on. Debian 12's compiler is GCC 12, so the pass is off for everything.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options(-fno-tree-slp-vectorize)
endif()

# Warnings for our code only; no -ffast-math anywhere: both backends must round alike.
set(IDVR_WARNINGS -Wall -Wextra -Wno-unused-parameter)

find_package(glm REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(TBB REQUIRED)
find_package(hwy REQUIRED)
find_package(embree 3 REQUIRED)
find_package(CLI11 REQUIRED)
# zlib: the NRRD check inflates gzip payloads before teem does (teem leaks when that fails).
find_package(ZLIB REQUIRED)
# PNG slice stacks are read with libpng directly (common/src/png_slice.hpp says why).
find_package(PNG REQUIRED)
# Float EXR output (images, AOVs) is written with OpenEXR directly (common/src/exr_writer.hpp).
find_package(OpenEXR 3 CONFIG REQUIRED)
# ITKNrrdIO: teem itself, called directly to read NRRD voxels (common/src/volume_io_itk.cpp).
find_package(ITK REQUIRED COMPONENTS ITKIOImageBase ITKIONIFTI ITKIONRRD ITKNrrdIO ITKIOMeta ITKIOGDCM)
# Debian 12's OpenImageIO CMake config names /usr/include/opencv4 and fails without it;
# its pkg-config file works.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)

add_subdirectory(common)
add_subdirectory(reference)
add_subdirectory(fast)
add_subdirectory(cli)

if(IDVR_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(IDVR_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
