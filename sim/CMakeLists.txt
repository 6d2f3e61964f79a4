# knitcal::sim — the yarn-level swatch model: topology, layout, DoFs, energies, assembly, I/O.
file(GLOB_RECURSE KNITCAL_SIM_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(knitcal_sim ${KNITCAL_SIM_SOURCES})
add_library(knitcal::sim ALIAS knitcal_sim)
target_include_directories(knitcal_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(knitcal_sim
  PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX
  PRIVATE tomlplusplus::tomlplusplus ${HDF5_C_LIBRARIES} ${CHOLMOD_LIBRARY})
target_include_directories(knitcal_sim PRIVATE ${HDF5_C_INCLUDE_DIRS} ${CHOLMOD_INCLUDE_DIR})
target_compile_definitions(knitcal_sim PRIVATE ${HDF5_C_DEFINITIONS})
