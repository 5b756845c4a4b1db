target_sources(entangle_lib PRIVATE
  case_file.cpp
  study_file.cpp
  checkpoint.cpp
  sample_file.cpp
  fibre_output.cpp
  checked_yaml.cpp
  vtk_writer.cpp
)
