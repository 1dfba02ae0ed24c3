file(GLOB WS_JOBS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
if(WS_JOBS_SOURCES)
  add_library(wheelsight_jobs STATIC ${WS_JOBS_SOURCES})
  set(WS_JOBS_SCOPE PUBLIC)
else()  # a module whose sources have not landed yet
  add_library(wheelsight_jobs INTERFACE)
  set(WS_JOBS_SCOPE INTERFACE)
endif()
target_include_directories(wheelsight_jobs ${WS_JOBS_SCOPE} ${PROJECT_SOURCE_DIR})
# run_job, suite and study drive the simulator (sensors -> sim -> scenes) and
# the detectors, then score with eval and write the report.
target_link_libraries(wheelsight_jobs ${WS_JOBS_SCOPE} wheelsight_eval wheelsight_sensors wheelsight_detect wheelsight_scenes)
