find_package(GTest REQUIRED)
include(GoogleTest)

# Pure isph tests: no LIGGGHTS.
file(GLOB ISPH_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/isph/*.cpp)
if(ISPH_TEST_SOURCES)
  add_executable(isph_unit_tests ${ISPH_TEST_SOURCES})
  target_link_libraries(isph_unit_tests PRIVATE isph GTest::gtest GTest::gtest_main isphdem_warnings)
  gtest_discover_tests(isph_unit_tests DISCOVERY_TIMEOUT 60)
endif()

# Coupling tests run a LIGGGHTS instance inside the test; each is registered at 1 and 2 ranks.
file(GLOB COUPLING_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/coupling/*.cpp)
add_executable(coupling_unit_tests ${COUPLING_TEST_SOURCES})
target_link_libraries(coupling_unit_tests PRIVATE coupling GTest::gtest isphdem_warnings)
foreach(np 1 2)
  add_test(NAME coupling_np${np}
           COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} --oversubscribe
                   $<TARGET_FILE:coupling_unit_tests>)
  set_tests_properties(coupling_np${np} PROPERTIES
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1"
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} TIMEOUT 300)
endforeach()
