# knitcal::protocols — swatch lab protocols (tensile, shear, bend, release, relax), curves and KES figures.
file(GLOB_RECURSE KNITCAL_PROTOCOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(knitcal_protocols ${KNITCAL_PROTOCOL_SOURCES})
add_library(knitcal::protocols ALIAS knitcal_protocols)
target_link_libraries(knitcal_protocols PUBLIC knitcal::sim PRIVATE GSL::gsl tomlplusplus::tomlplusplus)
