# knitcal::reports — gnuplot figures, markdown reports, VTK export and studies.
file(GLOB_RECURSE KNITCAL_REPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(knitcal_reports ${KNITCAL_REPORT_SOURCES})
add_library(knitcal::reports ALIAS knitcal_reports)
target_link_libraries(knitcal_reports PUBLIC knitcal::protocols knitcal::fit)
# result_file.cpp lists groups and attribute types with the HDF5 C API.
target_include_directories(knitcal_reports PRIVATE ${HDF5_C_INCLUDE_DIRS})
target_compile_definitions(knitcal_reports PRIVATE ${HDF5_C_DEFINITIONS})
target_link_libraries(knitcal_reports PRIVATE ${HDF5_C_LIBRARIES})
