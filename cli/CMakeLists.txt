# One source, linked twice: idvr (fast) and idvr-reference (reference).
file(GLOB IDVR_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(variant IN ITEMS fast reference)
  if(variant STREQUAL "fast")
    set(exe idvr)
  else()
    set(exe idvr-reference)
  endif()
  add_executable(${exe} ${IDVR_CLI_SOURCES})
  target_link_libraries(${exe} PRIVATE idvr::${variant} CLI11::CLI11 nlohmann_json::nlohmann_json)
  target_compile_options(${exe} PRIVATE ${IDVR_WARNINGS})
endforeach()

# idvr::backend follows IDVR_BACKEND, for programs that want "the default backend".
add_library(idvr_backend INTERFACE)
target_link_libraries(idvr_backend INTERFACE idvr::${IDVR_BACKEND})
add_library(idvr::backend ALIAS idvr_backend)
