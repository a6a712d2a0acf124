# The Fortran interface (pbvr.f90: bind(C) declarations of the C API) and its example, built with
# -DPBVR_BUILD_FORTRAN=ON. Installed as source (share/pbvr/fortran): .mod files are compiler-specific.
add_executable(insitu_fortran pbvr.f90 insitu_fortran.f90)
target_link_libraries(insitu_fortran PRIVATE pbvr_library MPI::MPI_Fortran)
