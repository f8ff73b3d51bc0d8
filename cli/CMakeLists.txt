# One source, compiled once and linked twice: idvr (fast) and idvr-reference (reference). The
# sources call the backend only through idvr/render.hpp, whose definitions the backend's thin
# library provides at link time, so the objects are the same for both (and every build, the
# sanitizer ones included, compiles them once, not twice).
file(GLOB IDVR_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(IDVR_CLI_SOURCES)
add_library(idvr_cli_objects OBJECT ${IDVR_CLI_SOURCES})
target_link_libraries(idvr_cli_objects PUBLIC idvr::common CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(idvr_cli_objects PRIVATE ${IDVR_WARNINGS})
target_compile_definitions(idvr_cli_objects PRIVATE IDVR_VERSION="${PROJECT_VERSION}")
set(IDVR_VARIANTS reference)
if(TARGET idvr_fast)
  list(APPEND IDVR_VARIANTS fast)
endif()
foreach(variant IN LISTS IDVR_VARIANTS)
  if(variant STREQUAL "fast")
    set(exe idvr)
  else()
    set(exe idvr-reference)
  endif()
  add_executable(${exe})
  target_link_libraries(${exe} PRIVATE idvr_cli_objects idvr::${variant})
endforeach()
endif()

# idvr::backend follows IDVR_BACKEND, for programs that want "the default backend".
add_library(idvr_backend INTERFACE)
if(TARGET idvr_${IDVR_BACKEND})
  target_link_libraries(idvr_backend INTERFACE idvr::${IDVR_BACKEND})
endif()
add_library(idvr::backend ALIAS idvr_backend)
