# knitcal::fit — Ceres least-squares fits of material parameters to target curves.
file(GLOB_RECURSE KNITCAL_FIT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(knitcal_fit ${KNITCAL_FIT_SOURCES})
add_library(knitcal::fit ALIAS knitcal_fit)
target_link_libraries(knitcal_fit PUBLIC knitcal::protocols PRIVATE Ceres::ceres tomlplusplus::tomlplusplus)
