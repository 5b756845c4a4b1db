target_sources(entangle_lib PRIVATE fibre_model.cpp boundary.cpp fibre_problem.cpp)
