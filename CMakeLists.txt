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
)

add_service_files(FILES
  RequestImage.srv
  RequestFeatures.srv
  RequestServoVelocityVector.srv
  RequestEndpointState.srv
  PauseRequest.srv
)

add_action_files(FILES
  MoveArm.action
)

generate_messages(DEPENDENCIES std_msgs sensor_msgs geometry_msgs actionlib_msgs)

catkin_package(CATKIN_DEPENDS message_runtime std_msgs sensor_msgs geometry_msgs actionlib_msgs baxter_core_msgs)

catkin_install_python(PROGRAMS
  scripts/eyeinhand
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)

install(DIRECTORY launch config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  catkin_install_python(PROGRAMS
    test/integration/features_fixture
    test/integration/test_interfaces
    DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
  )
  add_rostest(test/integration/interfaces.test)
endif()
