include(GoogleTest)
# One test executable per module folder: tests/<module>/*_test.cc, linked
# against that module (and what it needs to build test inputs).
set(WS_REALDATA_DIR ${PROJECT_SOURCE_DIR}/../shared/realdata)
set(WS_TEST_LIBS_core wheelsight_core)
set(WS_TEST_LIBS_scenes wheelsight_scenes)
set(WS_TEST_LIBS_sim wheelsight_sim)
set(WS_TEST_LIBS_sensors wheelsight_sensors)
set(WS_TEST_LIBS_detect wheelsight_detect wheelsight_sensors)
set(WS_TEST_LIBS_live wheelsight_live)
# eval's tests simulate their inputs (sensors); the ego-motion diagnosis test
# makes its detections with jobs::RunJob.
set(WS_TEST_LIBS_eval wheelsight_eval wheelsight_detect wheelsight_sensors wheelsight_jobs)
set(WS_TEST_LIBS_jobs wheelsight_jobs)
set(WS_TEST_LIBS_tools wheelsight_jobs wheelsight_eval wheelsight_live wheelsight_detect wheelsight_sensors)
# Every test's scratch files (::testing::TempDir() and
# std::filesystem::temp_directory_path() both follow TMPDIR) go to one folder
# in the build tree, emptied when a ctest run starts (fixture ws_test_tmp),
# so a run's ws_* folders (about 1 GB a `make test`) do not pile up in /tmp.
set(WS_TEST_TMPDIR ${PROJECT_BINARY_DIR}/test-tmp)
add_test(NAME ws_test_tmp_fresh
         COMMAND ${CMAKE_COMMAND} -DDIR=${WS_TEST_TMPDIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/fresh_dir.cmake)
set_tests_properties(ws_test_tmp_fresh PROPERTIES FIXTURES_SETUP ws_test_tmp)
foreach(module core scenes sim sensors detect live eval jobs tools)
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*.cc)
  if(sources)
    add_executable(${module}_tests ${sources})
    target_link_libraries(${module}_tests PRIVATE ${WS_TEST_LIBS_${module}} GTest::gtest GTest::gmock GTest::gtest_main)
    target_include_directories(${module}_tests PRIVATE ${PROJECT_SOURCE_DIR})
    target_compile_definitions(${module}_tests PRIVATE
      WS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      WS_REALDATA_DIR="${WS_REALDATA_DIR}"
      WS_WHEELSIGHT_BIN="${PROJECT_BINARY_DIR}/tools/wheelsight")
    gtest_discover_tests(${module}_tests DISCOVERY_TIMEOUT 120
                         PROPERTIES TIMEOUT 900 ENVIRONMENT TMPDIR=${WS_TEST_TMPDIR} FIXTURES_REQUIRED ws_test_tmp)
  endif()
endforeach()
# The random suite in 4 shards through GNU parallel, merged byte for byte
# (skipped, exit 77, where parallel is missing).
add_test(NAME RandomSuite.FourShardsThroughGnuParallelMergeByteForByte
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/tools/random_shards.sh $<TARGET_FILE:wheelsight> ${WS_TEST_TMPDIR}/random_shards)
set_tests_properties(RandomSuite.FourShardsThroughGnuParallelMergeByteForByte PROPERTIES
                     SKIP_RETURN_CODE 77 TIMEOUT 900 FIXTURES_REQUIRED ws_test_tmp)
