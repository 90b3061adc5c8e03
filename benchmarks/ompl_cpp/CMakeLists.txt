# OMPL's C++ TSRRT on planar-chain scenes written by ompl-taskspace: an optional benchmark tool, never needed by
# the package. Needs OMPL's C++ library with headers (1.5 or later, e.g. Debian's libompl-dev), Eigen 3, Boost
# and CMake:
#   cmake -S benchmarks/ompl_cpp -B benchmarks/ompl_cpp/build && cmake --build benchmarks/ompl_cpp/build -j1
cmake_minimum_required(VERSION 3.16)
project(ompl_cpp_tsrrt CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(ompl REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(Boost REQUIRED)

# Debian's omplConfig.cmake lists Boost's development symlinks (libboost_serialization.so, ...) beside libompl,
# which only Boost's -dev packages install; libompl.so records its own runtime dependencies, so the missing ones
# are dropped here rather than required.
set(OMPL_LINK_LIBRARIES)
foreach(lib ${OMPL_LIBRARIES})
  if(NOT IS_ABSOLUTE "${lib}" OR EXISTS "${lib}")
    list(APPEND OMPL_LINK_LIBRARIES "${lib}")
  endif()
endforeach()

add_executable(tsrrt_planar tsrrt_planar.cpp)
target_compile_definitions(tsrrt_planar PRIVATE BOOST_BIND_GLOBAL_PLACEHOLDERS)
target_include_directories(tsrrt_planar PRIVATE ${OMPL_INCLUDE_DIRS} ${Boost_INCLUDE_DIRS})
target_link_libraries(tsrrt_planar PRIVATE ${OMPL_LINK_LIBRARIES} Eigen3::Eigen)
