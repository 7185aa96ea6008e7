cmake_minimum_required(VERSION 3.20)
project(evtorque VERSION 0.1.0 LANGUAGES C CXX)

set(EVTORQUE_MODEL_VERSION "10") # version of the physical model and its numerics; part of cache keys
option(EVTORQUE_WERROR "treat warnings as errors" ON)
set(EVTORQUE_SANITIZE "" CACHE STRING "comma-separated sanitizers, e.g. address,undefined")

set(CMAKE_C_STANDARD 17)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# Release builds link with link-time optimisation: a simulation step calls across the core's
# files (alloc -> dt -> mot -> inv, bat, veh), and inlining across them saves about 7 % of a
# batch simulation's instructions (docs/performance-history.md). Sanitizer and fuzz builds are not
# Release builds and stay as they are.
include(CheckIPOSupported)
if(CMAKE_BUILD_TYPE STREQUAL "Release" AND NOT EVTORQUE_SANITIZE)
  check_ipo_supported(RESULT ev_ipo_ok OUTPUT ev_ipo_msg LANGUAGES C CXX)
  if(ev_ipo_ok)
    set(CMAKE_INTERPROCEDURAL_OPTIMIZATION ON)
  else()
    message(STATUS "link-time optimisation not available: ${ev_ipo_msg}")
  endif()
endif()

# Profile-guided optimisation of Release builds (docs/performance.md): before the programs are
# compiled, an instrumented evtorque is built in pgo-train/ below the build directory
# (EVTORQUE_PGO=generate) and runs tools/pgo_train.sh, a mix of what users run; the counts it
# writes to pgo-profile/ tell the compiler which branches and calls are hot. They are named by
# the object files' paths below each build directory, so the two builds match. Code the training
# does not reach is optimised as without a profile, and a source changed since the training
# trains again first. The training build gets this build's compiler and flags: GCC stops on
# counts from differently compiled code (under -Werror: "missing counts for called function").
# The floating-point code is the same either way: the same bytes out, about 10 % fewer
# instructions. EVTORQUE_PGO=OFF: a plain Release build.
set(EVTORQUE_PGO "ON" CACHE STRING "profile-guided optimisation of Release builds: ON or OFF")
if(NOT EVTORQUE_PGO STREQUAL "generate") # the training build is told where they go
  set(EVTORQUE_PGO_DIR "${CMAKE_BINARY_DIR}/pgo-profile")
endif()
set(ev_pgo_use OFF)
if(EVTORQUE_PGO AND NOT EVTORQUE_SANITIZE AND CMAKE_C_COMPILER_ID STREQUAL "GNU")
  include(CheckCCompilerFlag)
  check_c_compiler_flag(-fprofile-prefix-path=${CMAKE_BINARY_DIR} ev_pgo_prefix_ok)
  if(NOT ev_pgo_prefix_ok)
    message(STATUS "profile-guided optimisation off: it needs GCC 12 or later")
  elseif(EVTORQUE_PGO STREQUAL "generate")
    add_compile_options(-fprofile-generate=${EVTORQUE_PGO_DIR} -fprofile-update=prefer-atomic
      -fprofile-prefix-path=${CMAKE_BINARY_DIR})
    add_link_options(-fprofile-generate=${EVTORQUE_PGO_DIR})
  elseif(CMAKE_BUILD_TYPE STREQUAL "Release")
    set(ev_pgo_use ON)
    add_compile_options(-fprofile-use=${EVTORQUE_PGO_DIR} -fprofile-partial-training
      -fprofile-prefix-path=${CMAKE_BINARY_DIR} -Wno-missing-profile -Wno-coverage-mismatch)
  endif()
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
pkg_check_modules(NETTLE REQUIRED IMPORTED_TARGET nettle)
pkg_check_modules(DCONV REQUIRED IMPORTED_TARGET double-conversion)

# Warnings and sanitizers for every target of the project.
add_library(ev_flags INTERFACE)
target_compile_options(ev_flags INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wdouble-promotion
  $<$<COMPILE_LANGUAGE:C>:-Wstrict-prototypes> $<$<COMPILE_LANGUAGE:C>:-Wmissing-prototypes> -Wvla
  -Wformat=2 -Wno-format-nonliteral)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
target_compile_definitions(ev_flags INTERFACE _POSIX_C_SOURCE=200809L)
if(EVTORQUE_WERROR)
  target_compile_options(ev_flags INTERFACE -Werror)
endif()
if(EVTORQUE_SANITIZE)
  target_compile_options(ev_flags INTERFACE -fsanitize=${EVTORQUE_SANITIZE} -fno-omit-frame-pointer
    -fno-sanitize-recover=all)
  target_link_options(ev_flags INTERFACE -fsanitize=${EVTORQUE_SANITIZE})
endif()

# Built-in driving cycles: generated C tables from cycles/*.csv (no file is read at run time).
set(EVTORQUE_CYCLES
  "wltc_class3b=WLTC class 3b" "wltc_class3a=WLTC class 3a" "wltc_class2=WLTC class 2"
  "wltc_class1=WLTC class 1" "nedc=NEDC" "udds=EPA UDDS (LA-4)" "ftp75=EPA FTP-75"
  "hwfet=EPA HWFET" "us06=EPA US06" "sc03=EPA SC03" "artemis_urban=Artemis urban (CADC)"
  "artemis_rural=Artemis rural road (CADC)" "artemis_motorway_130=Artemis motorway 130 (CADC)")
set(cycle_args "")
set(cycle_csvs "")
foreach(entry IN LISTS EVTORQUE_CYCLES)
  string(REGEX REPLACE "=.*" "" name "${entry}")
  list(APPEND cycle_args "${entry}=${CMAKE_CURRENT_SOURCE_DIR}/cycles/${name}.csv")
  list(APPEND cycle_csvs "${CMAKE_CURRENT_SOURCE_DIR}/cycles/${name}.csv")
endforeach()
add_executable(gen_cycles tools/gen_cycles.c)
target_link_libraries(gen_cycles PRIVATE ev_flags)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/cyc_data.c
  COMMAND gen_cycles ${CMAKE_CURRENT_BINARY_DIR}/cyc_data.c ${cycle_args}
  DEPENDS gen_cycles ${cycle_csvs}
  COMMENT "Generating the built-in cycle tables" VERBATIM)

add_library(evcore STATIC core/ev.c core/ev_num.c core/veh.c core/veh_perf.c core/cyc.c core/gbx.c core/inv.c
  core/bat.c core/mot.c core/mot_pmsm.c core/mot_im.c core/mot_srm.c core/dt.c core/alloc.c core/sim.c core/siz.c
  ${CMAKE_CURRENT_BINARY_DIR}/cyc_data.c)
target_include_directories(evcore PUBLIC core)
target_link_libraries(evcore PUBLIC m PRIVATE ev_flags)

# The result schemas of schema/, built into the programs (the daemon serves them and the
# OpenAPI document holds them wherever it is started from).
set(EVTORQUE_RESULT_SCHEMAS simulate-result map-result losses-result performance-result
  sizing-result sweep-result cycles-result cycle-result presets-result)
set(schema_args "")
set(schema_files "")
foreach(name IN LISTS EVTORQUE_RESULT_SCHEMAS)
  list(APPEND schema_args "${name}=${CMAKE_CURRENT_SOURCE_DIR}/schema/${name}.json")
  list(APPEND schema_files "${CMAKE_CURRENT_SOURCE_DIR}/schema/${name}.json")
endforeach()
add_executable(gen_text tools/gen_text.c)
target_link_libraries(gen_text PRIVATE ev_flags)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/schema_data.c
  COMMAND gen_text ${CMAKE_CURRENT_BINARY_DIR}/schema_data.c api_result_schemas ${schema_args}
  DEPENDS gen_text ${schema_files}
  COMMENT "Embedding the result schemas" VERBATIM)

configure_file(server/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/version.h @ONLY)

find_package(Threads REQUIRED)
add_library(evapi STATIC server/api_error.c server/api_decode.c server/api_spec.c
  server/api_spec_fields.c server/api_spec_special.c server/api_spec_cycle.c server/api_cycle_catalog.c server/api_presets.c server/api_perf.c server/api_model.c
  server/api_losses.c server/api_map.c server/api_sim.c
  server/api_size.c server/api_work.c server/api_powertrain.c server/api_cache.c
  server/api_text.c server/api_json.c server/api_dtoa.cc ${CMAKE_CURRENT_BINARY_DIR}/schema_data.c)
target_include_directories(evapi PUBLIC server ${CMAKE_CURRENT_BINARY_DIR})
# double-conversion from its static archive where the -dev package has it (Debian's does), and
# the C++ runtime it needs linked in: a process then maps no libstdc++ (about 2 MB and thousands
# of relocations), 1.5 ms less for every `evtorque` run (docs/performance-history.md, twelfth round).
# Sanitizer builds link it as a shared library.
if(NOT EVTORQUE_SANITIZE)
  find_library(EV_DCONV_A NAMES libdouble-conversion.a HINTS ${DCONV_LIBRARY_DIRS})
endif()
if(EV_DCONV_A)
  message(STATUS "double-conversion: static (${EV_DCONV_A})")
  target_include_directories(evapi PRIVATE ${DCONV_INCLUDE_DIRS})
  target_link_libraries(evapi PUBLIC evcore PkgConfig::CJSON PkgConfig::NETTLE ${EV_DCONV_A}
    Threads::Threads PRIVATE ev_flags)
  target_link_options(evapi INTERFACE -static-libstdc++ -static-libgcc)
else()
  target_link_libraries(evapi PUBLIC evcore PkgConfig::CJSON PkgConfig::NETTLE PkgConfig::DCONV
    Threads::Threads PRIVATE ev_flags)
endif()

add_executable(evtorque server/cli_main.c server/cli_cmds.c server/cli_batch.c)
target_link_libraries(evtorque PRIVATE evapi Threads::Threads ev_flags)
# The CLI takes nettle from its static archive too (one library fewer to map and relocate: 0.4 ms
# a run); the daemon keeps the shared one, which GnuTLS (libmicrohttpd's) loads anyway.
if(EV_DCONV_A)
  find_library(EV_NETTLE_A NAMES libnettle.a HINTS ${NETTLE_LIBRARY_DIRS})
  if(EV_NETTLE_A)
    target_link_libraries(evtorque PRIVATE ${EV_NETTLE_A})
  endif()
endif()
pkg_check_modules(MHD REQUIRED IMPORTED_TARGET libmicrohttpd)
pkg_check_modules(SQLITE REQUIRED IMPORTED_TARGET sqlite3)
add_library(evsrv STATIC server/srv_http.c server/srv_routes.c server/srv_cache.c
  server/srv_pool.c server/srv_jobs.c server/srv_metrics.c server/srv_openapi.c)
target_link_libraries(evsrv PUBLIC evapi PkgConfig::MHD PkgConfig::SQLITE Threads::Threads PRIVATE ev_flags)
add_executable(evtorqued server/srv_main.c)

# The dashboard's Plotly (static/vendor/plotly.min.js) from the npm lockfile, so the CMake build
# alone gives a daemon that serves a working dashboard (tools/vendor.cmake).
find_program(EVTORQUE_NPM npm)
if(NOT EVTORQUE_NPM)
  set(EVTORQUE_NPM "")
endif()
add_custom_target(dashboard_vendor ALL
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_CURRENT_SOURCE_DIR} -DNPM=${EVTORQUE_NPM}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/tools/vendor.cmake
  COMMENT "The dashboard's Plotly" VERBATIM)
target_link_libraries(evtorqued PRIVATE evsrv ev_flags)

# mimalloc for the two programs (docs/architecture.md, dependencies): a request or a batch line
# allocates about 1200 small cJSON blocks and frees them together, which overflows glibc's small
# per-thread cache; mimalloc's free lists take them at a fraction of the cost. Sanitizer builds
# keep their own allocator; without the package the programs use glibc's.
if(NOT EVTORQUE_SANITIZE)
  find_package(mimalloc CONFIG QUIET)
endif()
if(mimalloc_FOUND)
  message(STATUS "malloc: mimalloc ${mimalloc_VERSION}")
  # kept though the link sees no call to it before link-time optimisation (--as-needed)
  foreach(prog evtorque evtorqued)
    target_link_libraries(${prog} PRIVATE -Wl,--push-state,--no-as-needed mimalloc -Wl,--pop-state)
  endforeach()
else()
  message(STATUS "malloc: the C library's (libmimalloc-dev not found or a sanitizer build)")
endif()

# The training run before anything is compiled with its counts (EVTORQUE_PGO above).
if(ev_pgo_use)
  file(GLOB ev_pgo_inputs CONFIGURE_DEPENDS core/*.[ch] server/*.[ch] server/*.cc server/*.in
    cycles/*.csv schema/*.json tools/gen_*.c)
  set(ev_pgo_stamp ${EVTORQUE_PGO_DIR}/.trained)
  set(ev_pgo_build ${CMAKE_BINARY_DIR}/pgo-train)
  include(ProcessorCount)
  ProcessorCount(ev_pgo_jobs) # the nested build sees no jobserver
  if(ev_pgo_jobs EQUAL 0)
    set(ev_pgo_jobs 2)
  endif()
  add_custom_command(
    OUTPUT ${ev_pgo_stamp}
    COMMAND ${CMAKE_COMMAND} -S ${CMAKE_CURRENT_SOURCE_DIR} -B ${ev_pgo_build} -G ${CMAKE_GENERATOR}
            -DCMAKE_BUILD_TYPE=Release -DCMAKE_C_COMPILER=${CMAKE_C_COMPILER}
            -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER} -DEVTORQUE_WERROR=${EVTORQUE_WERROR}
            "-DCMAKE_C_FLAGS=${CMAKE_C_FLAGS}" "-DCMAKE_CXX_FLAGS=${CMAKE_CXX_FLAGS}"
            "-DCMAKE_C_FLAGS_RELEASE=${CMAKE_C_FLAGS_RELEASE}"
            "-DCMAKE_CXX_FLAGS_RELEASE=${CMAKE_CXX_FLAGS_RELEASE}"
            -DEVTORQUE_PGO=generate -DEVTORQUE_PGO_DIR=${EVTORQUE_PGO_DIR}
    COMMAND ${CMAKE_COMMAND} -E env --unset=MAKEFLAGS --unset=MFLAGS
            ${CMAKE_COMMAND} --build ${ev_pgo_build} --target evtorque -j ${ev_pgo_jobs}
    COMMAND sh tools/pgo_train.sh ${ev_pgo_build}/evtorque ${EVTORQUE_PGO_DIR}
    DEPENDS ${ev_pgo_inputs} ${CMAKE_CURRENT_SOURCE_DIR}/tools/pgo_train.sh
            ${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists.txt
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
    COMMENT "Profile-guided optimisation: the instrumented build's training run" VERBATIM)
  add_custom_target(pgo_profile DEPENDS ${ev_pgo_stamp})
  # another training mix: every object again (a changed source alone is compiled again anyway)
  file(GLOB ev_pgo_objects_of CONFIGURE_DEPENDS core/*.c server/*.c server/*.cc)
  set_property(SOURCE ${ev_pgo_objects_of} APPEND PROPERTY OBJECT_DEPENDS
    ${CMAKE_CURRENT_SOURCE_DIR}/tools/pgo_train.sh)
  add_dependencies(evcore pgo_profile)
  add_dependencies(evapi pgo_profile)
  add_dependencies(evsrv pgo_profile)
endif()

# Tests: one executable per core module, the JSON layer, and the CLI contract.
enable_testing()
foreach(m num veh perf cyc gbx inv bat mot dt alloc sim siz)
  add_executable(test_${m} tests/core/test_${m}.c)
  target_include_directories(test_${m} PRIVATE tests)
  target_link_libraries(test_${m} PRIVATE evcore ev_flags)
  add_test(NAME core.${m} COMMAND test_${m})
endforeach()
add_executable(test_spec tests/api/test_spec.c)
target_include_directories(test_spec PRIVATE tests)
target_link_libraries(test_spec PRIVATE evapi ev_flags)
add_test(NAME api.spec COMMAND test_spec)
add_executable(test_alloc_cycles tests/api/test_alloc_cycles.c)
target_include_directories(test_alloc_cycles PRIVATE tests)
target_link_libraries(test_alloc_cycles PRIVATE evapi ev_flags)
add_test(NAME api.alloc_cycles COMMAND test_alloc_cycles)
add_executable(test_cache tests/api/test_cache.c)
target_include_directories(test_cache PRIVATE tests)
target_link_libraries(test_cache PRIVATE evapi ev_flags)
add_test(NAME api.cache COMMAND test_cache)
add_executable(test_sim_cycles tests/api/test_sim_cycles.c)
target_include_directories(test_sim_cycles PRIVATE tests)
target_link_libraries(test_sim_cycles PRIVATE evapi ev_flags)
add_test(NAME api.sim_cycles COMMAND test_sim_cycles)
add_executable(test_jobs tests/api/test_jobs.c)
target_include_directories(test_jobs PRIVATE tests server)
target_link_libraries(test_jobs PRIVATE evsrv ev_flags)
add_test(NAME api.jobs COMMAND test_jobs)
# The Python tests: test functions run by Debian's pytest (python3-pytest, tools/deps.sh test),
# each failing by name while the others run; binaries and root in the environment.
find_program(EVTORQUE_TEST_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT EVTORQUE_TEST_PYTHON)
  find_package(Python3 COMPONENTS Interpreter)
  set(EVTORQUE_TEST_PYTHON ${Python3_EXECUTABLE})
endif()
function(evtorque_pytest name file timeout)
  add_test(NAME ${name} COMMAND ${EVTORQUE_TEST_PYTHON} -m pytest -q -rf -p no:cacheprovider
    ${CMAKE_CURRENT_SOURCE_DIR}/${file})
  set_tests_properties(${name} PROPERTIES TIMEOUT ${timeout} ENVIRONMENT
    "EVTORQUE=$<TARGET_FILE:evtorque>;EVTORQUED=$<TARGET_FILE:evtorqued>;EVTORQUE_ROOT=${CMAKE_CURRENT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
endfunction()
if(EVTORQUE_TEST_PYTHON)
  evtorque_pytest(cli.contract tests/api/test_cli.py 600)
  evtorque_pytest(api.daemon tests/api/test_daemon.py 600)
  evtorque_pytest(api.faults tests/api/test_faults.py 600)
  evtorque_pytest(api.openapi tests/api/test_openapi.py 600)
  evtorque_pytest(api.packaging tests/api/test_packaging.py 600)
  evtorque_pytest(api.golden tests/golden/test_golden.py 900)
  evtorque_pytest(validation.epa2022 tests/validation/test_fidelity.py 600)
else()
  message(WARNING "no python3: the CLI, daemon and golden tests are not registered (tools/deps.sh test)")
endif()

# The dashboard in Debian's chromium through playwright-core (make installs both).
find_program(NODE_EXECUTABLE node)
if(NODE_EXECUTABLE)
  add_test(NAME browser.dashboard COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tests/browser/dashboard.test.mjs
    $<TARGET_FILE:evtorqued> ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(browser.dashboard PROPERTIES TIMEOUT 600 RUN_SERIAL ON)
else()
  message(WARNING "no node: the browser test is not registered (tools/deps.sh test)")
endif()

# Time bounds in the daemon and browser tests (a hostile request answered within 2 s, a page
# drawn within 60 s) are for a normal build; ThreadSanitizer runs the code 5-15 times slower.
if(EVTORQUE_SANITIZE MATCHES "thread" AND EVTORQUE_TEST_PYTHON AND NODE_EXECUTABLE)
  set_property(TEST api.daemon api.faults api.packaging browser.dashboard cli.contract api.golden
    APPEND PROPERTY ENVIRONMENT EVTORQUE_TEST_SLOWDOWN=10)
  set_tests_properties(api.daemon api.faults api.packaging browser.dashboard cli.contract api.golden
    PROPERTIES TIMEOUT 3000)
endif()

# Fuzz targets: replayed over their corpora in every test build; fuzzed by `make fuzz`
# (clang, -DEVTORQUE_FUZZ=ON: libFuzzer with ASan and UBSan).
option(EVTORQUE_FUZZ "build the libFuzzer targets (clang)" OFF)
if(EVTORQUE_FUZZ) # coverage feedback from every library, not only the target file
  target_compile_options(ev_flags INTERFACE -fsanitize=fuzzer-no-link)
  # 200 steps per simulation instead of 2,000,000: a standard or long cycle is refused at once
  # (422) instead of costing up to seconds of OPT under the coverage instrumentation, so the
  # fuzzer's time goes to new paths; short user cycles still run every strategy. Full cycles
  # are replayed at the normal cap by the test builds (the corpus, regress-* included).
  target_compile_definitions(evapi PRIVATE API_SIM_STEPS_MAX=200)
endif()
foreach(f spec cycle_csv routes)
  set(lib evapi)
  if(f STREQUAL "routes") # the daemon's handlers
    set(lib evsrv)
  endif()
  if(EVTORQUE_FUZZ)
    add_executable(fuzz_${f} tests/fuzz/fuzz_${f}.c)
    target_compile_options(fuzz_${f} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${f} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(fuzz_${f} PRIVATE ${lib} ev_flags)
  endif()
  add_executable(replay_${f} tests/fuzz/replay.c tests/fuzz/fuzz_${f}.c)
  target_link_libraries(replay_${f} PRIVATE ${lib} ev_flags)
  add_test(NAME fuzz.replay_${f} COMMAND replay_${f} ${CMAKE_CURRENT_SOURCE_DIR}/tests/fuzz/corpus/${f})
endforeach()

add_executable(bench_core tests/bench/bench_core.c)
target_link_libraries(bench_core PRIVATE evapi ev_flags)
# A study, not a benchmark of the product: what a table of each strategy's outcome would give in
# place of the exact allocation (docs/performance.md). Built with the benchmarks, run by hand.
add_executable(study_table tests/bench/study_table.c)
target_link_libraries(study_table PRIVATE evapi ev_flags)
