include(GoogleTest)
# One test executable per module folder: tests/<module>/*_test.cc, linked
# against that module (and what it needs to build test inputs).
set(WS_REALDATA_DIR ${PROJECT_SOURCE_DIR}/../shared/realdata)
set(WS_TEST_LIBS_core wheelsight_core)
set(WS_TEST_LIBS_scenes wheelsight_scenes)
set(WS_TEST_LIBS_sim wheelsight_sim)
set(WS_TEST_LIBS_sensors wheelsight_sensors)
set(WS_TEST_LIBS_detect wheelsight_detect wheelsight_sensors)
set(WS_TEST_LIBS_eval wheelsight_eval wheelsight_detect wheelsight_sensors)
set(WS_TEST_LIBS_tools wheelsight_eval wheelsight_detect wheelsight_sensors)
foreach(module core scenes sim sensors detect eval tools)
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*.cc)
  if(sources)
    add_executable(${module}_tests ${sources})
    target_link_libraries(${module}_tests PRIVATE ${WS_TEST_LIBS_${module}} GTest::gtest GTest::gmock GTest::gtest_main)
    target_include_directories(${module}_tests PRIVATE ${PROJECT_SOURCE_DIR})
    target_compile_definitions(${module}_tests PRIVATE
      WS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      WS_REALDATA_DIR="${WS_REALDATA_DIR}"
      WS_WHEELSIGHT_BIN="${PROJECT_BINARY_DIR}/tools/wheelsight")
    gtest_discover_tests(${module}_tests DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 900)
  endif()
endforeach()
