! In-situ rendering from Fortran through pbvr's C API: each rank owns a slab of n^3 hexahedra of
! the unit cube and a point field (a pulse moving along x); every 10 steps rank 0 writes a frame.
!   mpirun -np 2 insitu_fortran [outdir]
program insitu_fortran
  use mpi
  use pbvr
  implicit none
  integer, parameter :: n = 12, m = n + 1
  integer :: ierr, rank, nranks, i, j, k, c, v, step, i0, i1, np, nc, code
  integer, parameter :: corner(3, 8) = reshape([0,0,0, 1,0,0, 1,1,0, 0,1,0, 0,0,1, 1,0,1, 1,1,1, 0,1,1], [3, 8])
  real(c_double), allocatable, target :: xyz(:, :), f(:)
  integer(c_int64_t), allocatable, target :: conn(:), off(:)
  integer(c_int8_t), allocatable, target :: types(:)
  type(pbvr_mesh_view) :: view
  type(c_ptr) :: r, img
  character(len=256) :: outdir, path
  character(len=*), parameter :: frame = '{"image": {"width": 128, "height": 128}, ' // &
    '"camera": {"position": [2.4, -1.6, 1.9], "focal_point": [0.5, 0.5, 0.5], "view_up": [0, 0, 1]}, ' // &
    '"transfer_function": {"RGBPoints": [0, 0, 0, 1, 1, 1, 0.2, 0], "Points": [0, 0, 0.5, 0, 1, 0.9, 0.5, 0], ' // &
    '"range": [0, 1], "unit_distance": 0.1}, "render": {"passes": 16}}'

  call MPI_Init(ierr)
  call MPI_Comm_rank(MPI_COMM_WORLD, rank, ierr)
  call MPI_Comm_size(MPI_COMM_WORLD, nranks, ierr)
  outdir = '.'
  if (command_argument_count() > 0) call get_command_argument(1, outdir)
  i0 = n * rank / nranks; i1 = n * (rank + 1) / nranks
  np = (i1 - i0 + 1) * m * m; nc = (i1 - i0) * n * n
  allocate(xyz(3, np), f(np), conn(8 * nc), off(nc + 1), types(nc))
  do i = 0, i1 - i0; do j = 0, n; do k = 0, n
    xyz(:, 1 + (i * m + j) * m + k) = [real(i0 + i, c_double), real(j, c_double), real(k, c_double)] / n
  end do; end do; end do
  c = 0; off(1) = 0
  do i = 0, i1 - i0 - 1; do j = 0, n - 1; do k = 0, n - 1
    do v = 1, 8
      conn(8 * c + v) = ((i + corner(1, v)) * m + j + corner(2, v)) * m + k + corner(3, v)   ! 0-based
    end do
    c = c + 1; off(c + 1) = 8 * c; types(c) = 12_c_int8_t                                 ! VTK_HEXAHEDRON
  end do; end do; end do
  view%points = c_loc(xyz); view%point_count = np
  view%connectivity = c_loc(conn); view%connectivity_size = 8 * nc
  view%offsets = c_loc(off); view%cell_types = c_loc(types); view%cell_count = nc
  view%field%values = c_loc(f); view%field%tuples = np

  code = pbvr_create_f(MPI_COMM_WORLD, c_null_char, r)
  do step = 0, 20, 10
    f = exp(-((xyz(1, :) - 0.2 - 0.03 * step)**2 + (xyz(2, :) - 0.5)**2 + (xyz(3, :) - 0.5)**2) / 0.02)
    if (code == PBVR_OK .and. step == 0) code = pbvr_set_mesh(r, view)
    if (code == PBVR_OK .and. step > 0) code = pbvr_update_field(r, c_loc(f))
    if (code == PBVR_OK) code = pbvr_render(r, frame // c_null_char, img)
    if (code == PBVR_OK .and. rank == 0) then
      write(path, '(a, "/frame_", i5.5, ".png")') trim(outdir), step
      code = pbvr_image_write(img, trim(path) // c_null_char)
      print '(a)', trim(path)
    end if
    if (code /= PBVR_OK) exit
    call pbvr_image_free(img)
  end do
  if (code /= PBVR_OK .and. rank == 0) print '("insitu_fortran: ", a)', pbvr_last_error()
  call pbvr_destroy(r)
  call MPI_Finalize(ierr)
  if (code /= PBVR_OK) error stop 1
end program
