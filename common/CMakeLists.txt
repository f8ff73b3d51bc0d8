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
  PRIVATE nlohmann_json::nlohmann_json ZLIB::ZLIB PNG::PNG OpenEXR::OpenEXR ${ITK_LIBRARIES}
          ${CMAKE_DL_LIBS})
target_compile_definitions(idvr_common PRIVATE ${ITK_DEFINITIONS})

# OpenImageIO in a module of its own, loaded with dlopen on the first image read or written
# (src/image_library.hpp says why). Built with idvr_common, found beside the executable or here.
add_library(idvr_oiio MODULE oiio/oiio_module.cpp)
target_include_directories(idvr_oiio PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(idvr_oiio PRIVATE PkgConfig::OIIO)
target_compile_options(idvr_oiio PRIVATE ${IDVR_WARNINGS})
set_target_properties(idvr_oiio PROPERTIES PREFIX "lib" OUTPUT_NAME idvr_oiio
                                           LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
add_dependencies(idvr_common idvr_oiio)
set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/src/image_library.cpp APPEND PROPERTY
             COMPILE_DEFINITIONS "IDVR_IMAGE_LIBRARY_BUILD_PATH=\"$<TARGET_FILE:idvr_oiio>\"")
