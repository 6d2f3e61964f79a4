# One test executable per *_test.cpp; tests mirror the source tree.
include(GoogleTest)
file(GLOB_RECURSE KNITCAL_TEST_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src ${KNITCAL_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE knitcal::sim knitcal::protocols knitcal::fit knitcal::reports GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    KNITCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    KNITCAL_BINARY_DIR="${PROJECT_BINARY_DIR}")
  set(labels unit)
  if(name MATCHES "stability")
    set(labels stability)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS ${labels})
endforeach()

add_test(NAME apps.swatch_command
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/swatch_command_test.sh $<TARGET_FILE:knitcal>
          ${PROJECT_SOURCE_DIR}/data)
add_test(NAME apps.simulate_command
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/simulate_command_test.sh $<TARGET_FILE:knitcal>)
add_test(NAME apps.run_command
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/run_command_test.sh $<TARGET_FILE:knitcal>)
add_test(NAME apps.study_command
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/study_command_test.sh $<TARGET_FILE:knitcal>)
add_test(NAME apps.fit_command
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/fit_command_test.sh $<TARGET_FILE:knitcal>)
set_tests_properties(apps.swatch_command apps.simulate_command apps.run_command apps.study_command apps.fit_command
                     PROPERTIES LABELS apps)
