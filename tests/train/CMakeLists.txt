# SPDX-License-Identifier: BSD-3-Clause
# The trainer's configuration and logging (include/wbwam/train/, docs/trainer.md).
if(TARGET wbwam::yaml)
  wbwam_add_test(train_config_test SOURCES config_test.cpp LIBS wbwam::yaml)
  target_compile_definitions(train_config_test PRIVATE WBWAM_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs")
endif()
wbwam_add_test(train_log_test SOURCES log_test.cpp)
if(TARGET wbwam::yaml AND TARGET wbwam::json)
  wbwam_add_test(train_trainer_test SOURCES trainer_test.cpp LIBS wbwam::yaml wbwam::json)
  wbwam_add_test(train_policy_test SOURCES policy_test.cpp LIBS wbwam::yaml wbwam::json wbwam_test_alloc_counter)
  # The video latents of a window and the trainer's video path (train/video_latents.hpp).
  wbwam_add_test(train_video_latents_test SOURCES video_latents_test.cpp LIBS wbwam::yaml wbwam::json)
endif()
# Data-parallel training (train/data_parallel.hpp): the single-process parts, then 2 ranks under mpirun.
if(TARGET wbwam::yaml AND TARGET wbwam::json)
  wbwam_add_test(train_data_parallel_test SOURCES data_parallel_test.cpp LIBS wbwam::yaml wbwam::json)
  find_program(WBWAM_MPIEXEC NAMES mpirun mpiexec HINTS ${MPIEXEC_EXECUTABLE})
  if(TARGET wbwam::mpi AND WBWAM_MPIEXEC)
    add_executable(train_mpi_trainer_test mpi_trainer_test.cpp)
    target_link_libraries(train_mpi_trainer_test PRIVATE wbwam::mpi wbwam::yaml wbwam::json)
    target_include_directories(train_mpi_trainer_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
    wbwam_target_defaults(train_mpi_trainer_test)
    wbwam_test_optimization(train_mpi_trainer_test)
    # Open MPI in a container: root allowed, 2 ranks on any core count, no CMA single-copy (ptrace).
    # Under AddressSanitizer (scripts/test.sh) leak detection is off for these programs: Open MPI
    # leaks at MPI_Finalize from plugins it has already unloaded, which no suppression can name
    # (reproduced with a 5-line MPI program); the trainer's own paths run under LeakSanitizer in
    # train_data_parallel_test and train_trainer_test.
    set(_mpi_env OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
                 OMPI_MCA_btl_vader_single_copy_mechanism=none ASAN_OPTIONS=detect_leaks=0)
    foreach(mode equivalence mismatch)
      add_test(NAME TrainMpi.${mode}
               COMMAND ${WBWAM_MPIEXEC} -np 2 $<TARGET_FILE:train_mpi_trainer_test> ${mode} ${CMAKE_CURRENT_BINARY_DIR}/mpi_test)
      set_tests_properties(TrainMpi.${mode} PROPERTIES ENVIRONMENT "${_mpi_env}" TIMEOUT 300 LABELS unit
                           PASS_REGULAR_EXPRESSION "${mode}: 0 failed checks over 2 ranks")
    endforeach()
  else()
    add_test(NAME TrainMpi.skipped COMMAND sh -c "echo 'skipped: no MPI (wbwam::mpi) or no mpirun found'; exit 77")
    set_tests_properties(TrainMpi.skipped PROPERTIES SKIP_RETURN_CODE 77 LABELS unit)
  endif()
endif()
# The command (examples/wbwam_train): a few steps on the shipped clips, a resume to the end, --help.
if(TARGET wbwam_train)
  set(_out ${CMAKE_CURRENT_BINARY_DIR}/wbwam_train_smoke)
  add_test(NAME wbwam_train_smoke
           COMMAND $<TARGET_FILE:wbwam_train> --config ${PROJECT_SOURCE_DIR}/configs/stage3_posttrain.yaml --out ${_out}
                   --set steps=4 --set batch_size=2 --set checkpoint_interval=2 --action-dim 16 --steps 2)
  set_tests_properties(wbwam_train_smoke PROPERTIES FIXTURES_SETUP wbwam_train_run LABELS example
                       PASS_REGULAR_EXPRESSION "done at step 2")
  add_test(NAME wbwam_train_smoke_resume
           COMMAND $<TARGET_FILE:wbwam_train> --resume ${_out}/checkpoint_00000002.safetensors --out ${_out})
  set_tests_properties(wbwam_train_smoke_resume PROPERTIES FIXTURES_REQUIRED wbwam_train_run LABELS example
                       PASS_REGULAR_EXPRESSION "done at step 4; checkpoints, train.csv, loss.svg")
  if(TARGET wbwam::mpi AND WBWAM_MPIEXEC)  # the command under mpirun: 2 ranks, rank 0 reports
    add_test(NAME wbwam_train_mpi
             COMMAND ${WBWAM_MPIEXEC} -np 2 $<TARGET_FILE:wbwam_train> --config ${PROJECT_SOURCE_DIR}/configs/stage3_posttrain.yaml
                     --out ${CMAKE_CURRENT_BINARY_DIR}/wbwam_train_mpi --set steps=2 --set batch_size=4 --action-dim 16)
    set_tests_properties(wbwam_train_mpi PROPERTIES LABELS example ENVIRONMENT "${_mpi_env}" TIMEOUT 300
                         PASS_REGULAR_EXPRESSION "data-parallel: 2 ranks, global batch 4 = 2 x 2 per rank.*done at step 2")
  endif()
  add_test(NAME wbwam_train_help COMMAND $<TARGET_FILE:wbwam_train> --help)
  set_tests_properties(wbwam_train_help PROPERTIES LABELS example
                       PASS_REGULAR_EXPRESSION "--resume.*--set.*--action-dim INT[^=]*=64.*optimizer.lr")
endif()
if(TARGET wbwam::yaml AND TARGET wbwam::json)
  wbwam_add_test(train_stages_test SOURCES stages_test.cpp LIBS wbwam::yaml wbwam::json)
endif()
# trainer_options::threads: 1 and 2 threads agree, 2 threads repeat bit for bit (issue 14).
if(TARGET wbwam::yaml AND TARGET wbwam::json)
  wbwam_add_test(train_trainer_threads_test SOURCES trainer_threads_test.cpp LIBS wbwam::yaml wbwam::json)
endif()
