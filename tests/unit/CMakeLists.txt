entangle_add_test(test_io unit io/test_checked_yaml.cpp io/test_vtk_writer.cpp)
entangle_add_test(test_beam unit beam/test_beam_element.cpp)
entangle_add_test(test_case_file unit io/test_case_file.cpp)
