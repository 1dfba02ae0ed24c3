file(GLOB WS_SENSORS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
if(WS_SENSORS_SOURCES)
  add_library(wheelsight_sensors STATIC ${WS_SENSORS_SOURCES})
  set(WS_SENSORS_SCOPE PUBLIC)
else()  # a module whose sources have not landed yet
  add_library(wheelsight_sensors INTERFACE)
  set(WS_SENSORS_SCOPE INTERFACE)
endif()
target_include_directories(wheelsight_sensors ${WS_SENSORS_SCOPE} ${PROJECT_SOURCE_DIR})
target_link_libraries(wheelsight_sensors ${WS_SENSORS_SCOPE} wheelsight_sim opencv_calib3d)
# Live sources (sensors/live_*.cc): libfreenect, OpenNI2, V4L2 through
# OpenCV videoio, the OpenCV window, and the detection pipeline for the runner.
find_package(PkgConfig REQUIRED)
pkg_check_modules(WS_FREENECT REQUIRED IMPORTED_TARGET libfreenect)
pkg_check_modules(WS_OPENNI2 REQUIRED IMPORTED_TARGET libopenni2)
target_link_libraries(wheelsight_sensors ${WS_SENSORS_SCOPE} wheelsight_detect opencv_videoio opencv_highgui
                      PkgConfig::WS_FREENECT PkgConfig::WS_OPENNI2 Threads::Threads)
