file(GLOB KNITCAL_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(knitcal ${KNITCAL_APP_SOURCES})
target_link_libraries(knitcal PRIVATE knitcal::sim knitcal::protocols knitcal::fit knitcal::reports CLI11::CLI11 ${CMAKE_DL_LIBS})
