cmake_minimum_required(VERSION 3.25)
project(hopperflow VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_C_FLAGS_RELEASE "-O3 -DNDEBUG")

option(HF_SANITIZE "Build with -fsanitize=address,undefined" OFF)
option(HF_WERROR "Treat warnings as errors" OFF)

find_package(PkgConfig REQUIRED)
find_package(GSL REQUIRED)
pkg_check_modules(INIH REQUIRED IMPORTED_TARGET inih)
find_package(OpenMP COMPONENTS C)

add_compile_options(-Wall -Wextra -Wshadow -Wstrict-prototypes)
if(HF_WERROR)
  add_compile_options(-Werror)
endif()
if(HF_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
# M_PI and friends, fsync, strdup: POSIX 2008
add_compile_definitions(_POSIX_C_SOURCE=200809L _DEFAULT_SOURCE)

file(GLOB_RECURSE HF_LIB_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*.c)
add_library(hopperflow_lib STATIC ${HF_LIB_SOURCES})
set_target_properties(hopperflow_lib PROPERTIES OUTPUT_NAME hopperflow)
target_include_directories(hopperflow_lib PUBLIC ${PROJECT_SOURCE_DIR}/include
                                          PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(hopperflow_lib PUBLIC GSL::gsl PkgConfig::INIH m)
if(OpenMP_C_FOUND)
  target_link_libraries(hopperflow_lib PUBLIC OpenMP::OpenMP_C)
endif()

file(GLOB HF_APP_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/app/*.c)
add_executable(hopperflow ${HF_APP_SOURCES})
target_include_directories(hopperflow PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(hopperflow PRIVATE hopperflow_lib)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()

# Benchmarks (bench/): bench_dem prints particle-steps/s; not tests.
add_subdirectory(bench)
