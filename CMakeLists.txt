cmake_minimum_required(VERSION 3.25)
project(toonkit VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(TOONKIT_BUILD_TESTS "Build the unit and end-to-end tests" ON)
option(TOONKIT_WERROR "Treat warnings as errors" OFF)
option(TOONKIT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

find_package(glm REQUIRED)
# OpenImageIO's CMake package on Debian 12 names /usr/include/opencv4 even without OpenCV
# installed, so it is found through pkg-config instead.
# Only the libtoonkit_oiio.so module links it (src/toonkit/CMakeLists.txt); PNG is libpng's.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
find_package(PNG REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
# jemalloc with transparent huge pages for the executables: a 1M-triangle frame touches
# ~150 MB of fresh memory, and 4 KiB page faults were more than half of a render's time
# on the measured machines (README, "Performance"). Not under the sanitizers, which bring
# their own allocator.
if(NOT TOONKIT_SANITIZE AND NOT TOONKIT_FUZZ)
  pkg_check_modules(JEMALLOC REQUIRED IMPORTED_TARGET jemalloc)
  add_library(toonkit_malloc OBJECT src/toonkit/util/malloc_conf.cpp)
  target_link_libraries(toonkit_malloc PUBLIC PkgConfig::JEMALLOC)
else()
  add_library(toonkit_malloc INTERFACE)
endif()

set(TOONKIT_WARNINGS -Wall -Wextra -Wpedantic)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # -Wrestrict has false positives on std::string concatenation in GCC 12 (GCC bug 105329).
  list(APPEND TOONKIT_WARNINGS -Wno-restrict)
endif()
if(TOONKIT_WERROR)
  list(APPEND TOONKIT_WARNINGS -Werror)
endif()
if(TOONKIT_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
elseif(TOONKIT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
# Release builds target an x86-64 microarchitecture level. "auto" (the default) is the
# highest level the build machine runs: x86-64-v4 (AVX-512) where it has it, which measured
# 8-10% faster on the headline frame than x86-64-v3 (AVX2, any x86 CPU since 2013-2017). A
# binary to copy to other machines wants the lowest level among them: -DTOONKIT_ARCH=x86-64-v3
# (or v2). toonkit refuses to start, with a one-line error, on a CPU below its level
# (src/cli/arch_check.cpp). -ffp-contract=off keeps the results the same bits whatever the
# level: no fused multiply-adds, and wider vectors round each lane as narrower ones do.
# Nothing reads errno or floating-point exception flags, so the vectorizer may ignore both.
set(TOONKIT_ARCH "auto" CACHE STRING "-march level of Release builds (auto: this machine's)")
set(TOONKIT_ARCH_LEVEL "${TOONKIT_ARCH}")
set(TOONKIT_X86 OFF)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(TOONKIT_X86 ON)
endif()
if(TOONKIT_ARCH STREQUAL "auto" AND NOT TOONKIT_X86)
  set(TOONKIT_ARCH_LEVEL "native")  # no x86-64 levels: the compiler's own for this machine
elseif(TOONKIT_ARCH STREQUAL "auto")
  try_run(arch_run arch_compiled ${CMAKE_BINARY_DIR}/arch_level ${CMAKE_SOURCE_DIR}/cmake/arch_level.cpp
          RUN_OUTPUT_VARIABLE arch_output)
  string(STRIP "${arch_output}" arch_output)
  if(arch_compiled AND arch_run EQUAL 0 AND arch_output MATCHES "^x86-64(-v[234])?$")
    set(TOONKIT_ARCH_LEVEL "${arch_output}")
  else()
    set(TOONKIT_ARCH_LEVEL "x86-64-v3")
  endif()
endif()
add_compile_options(-ffp-contract=off -fno-math-errno -fno-trapping-math)
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  message(STATUS "toonkit: Release build for ${TOONKIT_ARCH_LEVEL} (TOONKIT_ARCH=${TOONKIT_ARCH})")
  add_compile_options(-O3 -march=${TOONKIT_ARCH_LEVEL})
elseif(TOONKIT_X86)
  set(TOONKIT_ARCH_LEVEL "x86-64")
else()
  set(TOONKIT_ARCH_LEVEL "${CMAKE_SYSTEM_PROCESSOR}")
endif()

set(TOONKIT_TEMPLATES pov_templates/hbtoon.inc blender_scripts/hbtoon_blender.py
  thresholds/pov.json thresholds/blender.json thresholds/toonkit.json
  report_templates/validate.html report_templates/plan.html)
# The core library, one target per folder of src/toonkit/, each linked only to the layers
# below it (src/toonkit/CMakeLists.txt); toonkit_core is all of them.
add_subdirectory(src/toonkit)

add_executable(toonkit
  src/cli/arch_check.cpp
  src/cli/main.cpp
  src/cli/cmd_render.cpp
  src/cli/cmd_diff.cpp
  src/cli/common.cpp
  src/cli/cmd_export.cpp
  src/cli/cmd_validate.cpp
  src/cli/cmd_convert.cpp
  src/cli/cmd_plan.cpp
  src/cli/cmd_report.cpp
)
target_compile_options(toonkit PRIVATE ${TOONKIT_WARNINGS})
target_compile_definitions(toonkit PRIVATE TOONKIT_ARCH_LEVEL="${TOONKIT_ARCH_LEVEL}")
# The check runs before anything built for the level can: plain x86-64 code.
if(TOONKIT_X86)
  set_source_files_properties(src/cli/arch_check.cpp PROPERTIES COMPILE_OPTIONS "-march=x86-64")
endif()
target_link_libraries(toonkit PRIVATE toonkit_validate CLI11::CLI11 toonkit_malloc)

add_executable(toonkit_gen_assets tools/gen_assets.cpp)
target_link_libraries(toonkit_gen_assets PRIVATE toonkit_core)

if(TOONKIT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

option(TOONKIT_BUILD_BENCH "Build the Google Benchmark suite" ON)
if(TOONKIT_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_executable(toonkit_bench bench/raster_bench.cpp)
  target_link_libraries(toonkit_bench PRIVATE toonkit_core benchmark::benchmark toonkit_malloc)
  set_target_properties(toonkit_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
  # The llvmpipe reference (issue 18): the same passes on OpenGL ES 3 through EGL, for Mesa's
  # software rasterizer; built when Debian's libegl-dev and libgles-dev are installed.
  pkg_check_modules(GLREF QUIET IMPORTED_TARGET egl glesv2)
  if(GLREF_FOUND)
    add_executable(toonkit_gl_reference bench/gl_reference.cpp)
    target_compile_options(toonkit_gl_reference PRIVATE ${TOONKIT_WARNINGS})
    target_link_libraries(toonkit_gl_reference PRIVATE toonkit_core PkgConfig::GLREF)
    set_target_properties(toonkit_gl_reference PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
  else()
    message(STATUS "EGL/GLES not found: bench/gl_reference.cpp (the llvmpipe reference) is not built")
  endif()
endif()

# libFuzzer targets (clang only): cmake -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DTOONKIT_FUZZ=ON
option(TOONKIT_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
if(TOONKIT_FUZZ)
  foreach(target fuzz_unity_mat fuzz_json_material fuzz_gltf fuzz_image)
    add_executable(${target} fuzz/${target}.cpp)
    target_link_libraries(${target} PRIVATE toonkit_core)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
    set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  endforeach()
endif()
