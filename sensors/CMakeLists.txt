file(GLOB WS_SENSORS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
if(WS_SENSORS_SOURCES)
  add_library(wheelsight_sensors STATIC ${WS_SENSORS_SOURCES})
  set(WS_SENSORS_SCOPE PUBLIC)
else()  # a module whose sources have not landed yet
  add_library(wheelsight_sensors INTERFACE)
  set(WS_SENSORS_SCOPE INTERFACE)
endif()
target_include_directories(wheelsight_sensors ${WS_SENSORS_SCOPE} ${PROJECT_SOURCE_DIR})
# The simulated sensor models only: camera drivers and the live runner are in live/.
target_link_libraries(wheelsight_sensors ${WS_SENSORS_SCOPE} wheelsight_sim opencv_calib3d)
