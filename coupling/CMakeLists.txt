# The bridge: LIGGGHTS fix styles that own an isph::Solver. The only place that sees both.
file(GLOB COUPLING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/styles/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/style_registry.cpp)
add_library(coupling STATIC ${COUPLING_SOURCES})
target_include_directories(coupling PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/styles)
target_link_libraries(coupling PUBLIC isph LIGGGHTS::LIGGGHTS MPI::MPI_CXX PRIVATE isphdem_warnings)

add_executable(isphdem app/isphdem.cpp)
target_link_libraries(isphdem PRIVATE coupling isphdem_warnings)
# The executable lands at build/isphdem, where scripts and tests look for it.
set_target_properties(isphdem PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
