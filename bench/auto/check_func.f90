!----------------------------------------------------------------------
!  check_func.f90 : evaluate an equation file's FUNC outside AUTO, so the
!  Fortran right-hand side can be checked against the Python model.
!  stdin : NDIM NPAR / U(1:NDIM) / PAR(1:NPAR)
!  stdout: F(1:NDIM), DFDU (column-major), DFDP(:,1:NPAR) (column-major)
!  Link: gfortran -o check_func check_func.f90 model.o   (no AUTO library needed)
!----------------------------------------------------------------------
      PROGRAM CHECK_FUNC
      IMPLICIT NONE
      INTEGER NDIM, NPAR, ICP(1)
      DOUBLE PRECISION, ALLOCATABLE :: U(:), PAR(:), F(:), DFDU(:,:), DFDP(:,:)
      READ(*,*) NDIM, NPAR
      ALLOCATE(U(NDIM), PAR(MAX(NPAR,36)), F(NDIM), DFDU(NDIM,NDIM), DFDP(NDIM,MAX(NPAR,36)))
      PAR = 0.0D0
      DFDU = 0.0D0
      DFDP = 0.0D0
      ICP(1) = 1
      READ(*,*) U
      READ(*,*) PAR(1:NPAR)
      CALL FUNC(NDIM,U,ICP,PAR,2,F,DFDU,DFDP)
      WRITE(*,'(ES25.17)') F
      WRITE(*,'(ES25.17)') DFDU
      WRITE(*,'(ES25.17)') DFDP(:,1:NPAR)
      END PROGRAM CHECK_FUNC
