# idvr::reference_impl: the scalar specification in code (namespace idvr::reference).
# idvr::reference: the thin library that defines the public entry point by calling it.
file(GLOB IDVR_REFERENCE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM IDVR_REFERENCE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/entry_point.cpp)
add_library(idvr_reference_impl STATIC ${IDVR_REFERENCE_SOURCES})
add_library(idvr::reference_impl ALIAS idvr_reference_impl)
target_include_directories(idvr_reference_impl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(idvr_reference_impl PUBLIC idvr::common)
target_compile_options(idvr_reference_impl PRIVATE ${IDVR_WARNINGS})

add_library(idvr_reference STATIC entry_point.cpp)
add_library(idvr::reference ALIAS idvr_reference)
target_link_libraries(idvr_reference PUBLIC idvr::reference_impl)
