# idvr::common: the public API, IO, scene parsing, region meshes, images, phantoms.
file(GLOB IDVR_COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(idvr_common STATIC ${IDVR_COMMON_SOURCES})
add_library(idvr::common ALIAS idvr_common)
target_include_directories(idvr_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                       PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_options(idvr_common PRIVATE ${IDVR_WARNINGS})
# ITK's include directories and libraries stay private: only volume IO sources see ITK.
target_include_directories(idvr_common SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
target_link_libraries(idvr_common
  PUBLIC glm::glm TBB::tbb
  PRIVATE nlohmann_json::nlohmann_json PkgConfig::OIIO ZLIB::ZLIB ${ITK_LIBRARIES})
target_compile_definitions(idvr_common PRIVATE ${ITK_DEFINITIONS})
