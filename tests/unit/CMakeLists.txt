entangle_add_test(test_io unit io/test_checked_yaml.cpp io/test_vtk_writer.cpp)
entangle_add_test(test_checkpoint unit io/test_checkpoint.cpp)
target_link_libraries(test_checkpoint PRIVATE HDF5::HDF5) # the tests edit files with HDF5
entangle_add_test(test_case_file unit io/test_case_file.cpp io/test_sample_file.cpp
  io/test_study_file.cpp)
entangle_add_test(test_beam unit beam/test_beam_element.cpp)
entangle_add_test(test_geometry unit geometry/test_rotation.cpp)
entangle_add_test(test_model unit model/test_fibre_problem.cpp)
entangle_add_test(test_solver unit solver/test_solver.cpp)
entangle_add_test(test_sample unit sample/test_sample.cpp)
entangle_add_test(test_contact unit contact/test_contact_element.cpp contact/test_detection.cpp
  contact/test_contact_set.cpp)
entangle_add_test(test_restart unit simulation/test_restart.cpp simulation/test_remaining_time.cpp)
