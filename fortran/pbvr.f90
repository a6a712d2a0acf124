! pbvr's Fortran interface: bind(C) declarations of the C API (include/pbvr/pbvr.h), whose
! comments say what each call does. Compile this file with your program (it is installed as
! share/pbvr/fortran/pbvr.f90) and link libpbvr:  mpifort pbvr.f90 app.f90 -lpbvr
module pbvr
  use, intrinsic :: iso_c_binding
  implicit none
  integer(c_int), parameter :: PBVR_OK = 0, PBVR_ERROR_INTERNAL = 1, PBVR_ERROR_USAGE = 2, &
                               PBVR_ERROR_DATA = 3, PBVR_ERROR_DEVICE = 4
  integer(c_int), parameter :: PBVR_FLOAT32 = 0, PBVR_FLOAT64 = 1, PBVR_INT32 = 0, PBVR_INT64 = 1
  integer(c_int), parameter :: PBVR_POINT_DATA = 0, PBVR_CELL_DATA = 1, PBVR_MAGNITUDE = -1

  type, bind(C) :: pbvr_field_view
    type(c_ptr) :: values = c_null_ptr
    integer(c_int) :: type = PBVR_FLOAT64
    integer(c_int) :: association = PBVR_POINT_DATA
    integer(c_int64_t) :: tuples = 0
    integer(c_int) :: components = 1
    integer(c_int) :: component = 0
    type(c_ptr) :: name = c_null_ptr
    integer(c_int) :: borrow = 0
  end type

  ! Connectivity holds 0-based point indices (as in C), offsets cell_count + 1 entries from 0.
  type, bind(C) :: pbvr_mesh_view
    type(c_ptr) :: points = c_null_ptr
    integer(c_int) :: point_type = PBVR_FLOAT64
    integer(c_int64_t) :: point_count = 0
    type(c_ptr) :: connectivity = c_null_ptr
    integer(c_int) :: connectivity_type = PBVR_INT64
    integer(c_int64_t) :: connectivity_size = 0
    type(c_ptr) :: offsets = c_null_ptr
    integer(c_int) :: offset_type = PBVR_INT64
    type(c_ptr) :: cell_types = c_null_ptr
    integer(c_int64_t) :: cell_count = 0
    type(c_ptr) :: global_cell_ids = c_null_ptr
    type(c_ptr) :: ghost_cells = c_null_ptr
    type(pbvr_field_view) :: field
  end type

  interface
    ! comm: a Fortran MPI communicator (e.g. MPI_COMM_WORLD from `use mpi`).
    integer(c_int) function pbvr_create_f(comm, options_json, renderer) bind(C, name="pbvr_create_f")
      import :: c_int, c_char, c_ptr
      integer(c_int), value :: comm
      character(kind=c_char), dimension(*), intent(in) :: options_json
      type(c_ptr), intent(out) :: renderer
    end function
    subroutine pbvr_destroy(renderer) bind(C, name="pbvr_destroy")
      import :: c_ptr
      type(c_ptr), value :: renderer
    end subroutine
    integer(c_int) function pbvr_set_mesh(renderer, mesh) bind(C, name="pbvr_set_mesh")
      import :: c_int, c_ptr, pbvr_mesh_view
      type(c_ptr), value :: renderer
      type(pbvr_mesh_view), intent(in) :: mesh
    end function
    integer(c_int) function pbvr_update_field(renderer, values) bind(C, name="pbvr_update_field")
      import :: c_int, c_ptr
      type(c_ptr), value :: renderer, values
    end function
    integer(c_int) function pbvr_render(renderer, frame_json, image) bind(C, name="pbvr_render")
      import :: c_int, c_char, c_ptr
      type(c_ptr), value :: renderer
      character(kind=c_char), dimension(*), intent(in) :: frame_json
      type(c_ptr), intent(out) :: image
    end function
    integer(c_int) function pbvr_image_write(image, path) bind(C, name="pbvr_image_write")
      import :: c_int, c_char, c_ptr
      type(c_ptr), value :: image
      character(kind=c_char), dimension(*), intent(in) :: path
    end function
    subroutine pbvr_image_free(image) bind(C, name="pbvr_image_free")
      import :: c_ptr
      type(c_ptr), value :: image
    end subroutine
    type(c_ptr) function pbvr_last_error_c() bind(C, name="pbvr_last_error")
      import :: c_ptr
    end function
    integer(c_size_t) function c_strlen(s) bind(C, name="strlen")
      import :: c_size_t, c_ptr
      type(c_ptr), value :: s
    end function
  end interface

contains

  ! The message of the last failed call on this thread, as a Fortran string.
  function pbvr_last_error() result(message)
    character(len=:), allocatable :: message
    type(c_ptr) :: p
    character(kind=c_char), pointer :: chars(:)
    integer :: i, n
    p = pbvr_last_error_c()
    n = int(c_strlen(p))
    call c_f_pointer(p, chars, [n])
    allocate(character(len=n) :: message)
    do i = 1, n
      message(i:i) = chars(i)
    end do
  end function

end module pbvr
