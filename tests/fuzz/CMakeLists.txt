# libFuzzer targets (top-level option HF_FUZZ, clang only): one program per reader of outside
# data, fuzz_<target>.c, seeded by the corpus folder <target>/ next to it. tests/fuzz/run.sh
# replays the corpus and fuzzes; CTest (label "fuzz") replays the corpus.
set(HF_FUZZ_TARGETS config checkpoint bed csv analyse)
foreach(t ${HF_FUZZ_TARGETS})
  add_executable(fuzz_${t} fuzz_${t}.c)
  target_include_directories(fuzz_${t} PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/app)
  target_link_libraries(fuzz_${t} PRIVATE hopperflow_cli)
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer ${HF_FUZZ_SAN} -O1 -g
                                           -fno-omit-frame-pointer)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  if(BUILD_TESTING)
    add_test(NAME fuzz_replay_${t}
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run.sh --build ${CMAKE_BINARY_DIR}
                     --replay-only ${t})
    set_tests_properties(fuzz_replay_${t} PROPERTIES LABELS fuzz)
  endif()
endforeach()
target_compile_definitions(fuzz_checkpoint PRIVATE
                           HF_FUZZ_HOPPER_INI="${CMAKE_CURRENT_SOURCE_DIR}/hopper.ini")
