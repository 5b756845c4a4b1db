target_sources(entangle_lib PRIVATE runtime.cpp sparse_assembler.cpp linear_solver.cpp
  iterative_solver.cpp incremental_solver.cpp mumps_lu.cpp)
