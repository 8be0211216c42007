cmake_minimum_required(VERSION 3.0.2)
project(eyeinhand)

find_package(catkin REQUIRED COMPONENTS
  message_generation
  std_msgs
  sensor_msgs
  geometry_msgs
  actionlib_msgs
  baxter_core_msgs
)

catkin_python_setup()

add_message_files(FILES
  State.msg
  ChangeState.msg
  FruitFeatures.msg
  Keyframe.msg
  KeyframeGraph.msg
  SimGroundTruth.msg
  FruitDetections.msg
  FruitHypothesis.msg
  StemObstacle.msg
  WorldMap.msg
)

add_service_files(FILES
  RequestImage.srv
  RequestFeatures.srv
  RequestServoVelocityVector.srv
  RequestEndpointState.srv
  PauseRequest.srv
  QueryWorldMap.srv
  SetFruitStatus.srv
  ResetScene.srv
)

add_action_files(FILES
  MoveArm.action
)

generate_messages(DEPENDENCIES std_msgs sensor_msgs geometry_msgs actionlib_msgs)

catkin_package(CATKIN_DEPENDS message_runtime std_msgs sensor_msgs geometry_msgs actionlib_msgs baxter_core_msgs)

catkin_install_python(PROGRAMS
  scripts/eyeinhand
  scripts/fruit_detection_node
  scripts/image_acquisition_node
  scripts/visual_servo_control_node
  scripts/robot_control_right_arm
  scripts/application_control_node
  scripts/baxter_sim
  scripts/lsd_slam
  scripts/slam_bridge
  scripts/world_model
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)

# share/eyeinhand holds what the code finds through eyeinhand.config.PACKAGE_ROOT (config/, urdf/)
# and what roslaunch finds with $(find eyeinhand); package.xml, msg/, srv/ and action/ come with catkin
install(DIRECTORY config launch urdf DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
# the env-loader of launch/harvest_machines.launch's remote machines, found there as $(find eyeinhand)/tools/
# (a path in share/, beside launch/, not a node for rosrun)
#catkin_lint: ignore_once wrong_bin_install_destination
install(PROGRAMS tools/env_loader.sh DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/tools)

# --- visual servo: eyeinhand._visp, a pybind11 module around Debian's ViSP 3.5 (vpServo) -------------
find_package(VISP REQUIRED COMPONENTS visp_core visp_vs visp_visual_features)
find_package(pybind11 CONFIG REQUIRED)
pybind11_add_module(eyeinhand_visp cpp/visp_servo.cpp)
target_include_directories(eyeinhand_visp SYSTEM PRIVATE ${VISP_INCLUDE_DIRS})
target_link_libraries(eyeinhand_visp PRIVATE ${VISP_LIBRARIES})
set_target_properties(eyeinhand_visp PROPERTIES OUTPUT_NAME _visp
  LIBRARY_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_PYTHON_DESTINATION})
# catkin_lint does not know that pybind11_add_module defines a target
#catkin_lint: ignore_once undefined_target
install(TARGETS eyeinhand_visp LIBRARY DESTINATION ${CATKIN_PACKAGE_PYTHON_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  catkin_install_python(PROGRAMS
    test/integration/features_fixture
    test/integration/test_perception_acquisition
    test/integration/test_perception_detection
    test/integration/test_perception_sim_source
    test/integration/test_interfaces
    test/integration/test_sim
    test/integration/test_servo
    test/integration/test_robot_control
    test/integration/test_harvest
    test/integration/slam_scan_player
    test/integration/test_slam
    test/integration/test_camera_calibration
    test/integration/test_harvest_signals
    test/integration/test_harvest_plant
    test/integration/test_world_model
    test/integration/test_world_model_detection
    test/integration/test_bag_playback
    DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
  )
  # the .test files and their data, at the same place under share/ so that $(find eyeinhand)/test/...
  # resolves there too: `rostest eyeinhand NAME.test` runs from an install space
  install(DIRECTORY test/integration/ DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/test/integration
    FILES_MATCHING PATTERN "*.test" PATTERN "*.yaml")
  add_rostest(test/integration/interfaces.test)
  add_rostest(test/integration/sim.test)
  add_rostest(test/integration/perception_acquisition.test)
  add_rostest(test/integration/perception_detection.test)
  add_rostest(test/integration/perception_sim_source.test)
  add_rostest(test/integration/servo.test)
  add_rostest(test/integration/robot_control.test)
  add_rostest(test/integration/harvest_cycle.test)
  add_rostest(test/integration/harvest_cycle_loc05.test)
  add_rostest(test/integration/harvest_fault.test)
  add_rostest(test/integration/harvest_fault_servo.test)
  add_rostest(test/integration/harvest_fault_application.test)
  add_rostest(test/integration/harvest_fault_kill_control.test)
  add_rostest(test/integration/harvest_fault_kill_perception.test)
  add_rostest(test/integration/harvest_fault_kill_servo.test)
  add_rostest(test/integration/harvest_push.test)
  add_rostest(test/integration/harvest_reset.test)
  add_rostest(test/integration/harvest_signals.test)
  add_rostest(test/integration/harvest_plant.test)
  add_rostest(test/integration/harvest_views_none.test)
  add_rostest(test/integration/slam.test)
  add_rostest(test/integration/slam_monocular.test)
  add_rostest(test/integration/slam_sim_time.test)
  add_rostest(test/integration/camera_calibration.test)
  add_rostest(test/integration/world_model.test)
  add_rostest(test/integration/world_model_detection.test)
  add_rostest(test/integration/bag_playback.test)
  add_rostest(test/integration/harvest_machines.test)
endif()
