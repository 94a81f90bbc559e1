!----------------------------------------------------------------------
!  bru.f90 : Brusselator (AUTO-07p equation file)
!     x' = a - (b+1) x + x^2 y
!     y' = b x - x^2 y
!  PAR(1) = b (continuation parameter), PAR(2) = a (fixed, = 1)
!  Equilibrium (a, b/a); Hopf at b = 1 + a^2.
!----------------------------------------------------------------------
      SUBROUTINE FUNC(NDIM,U,ICP,PAR,IJAC,F,DFDU,DFDP)
      IMPLICIT NONE
      INTEGER, INTENT(IN) :: NDIM, ICP(*), IJAC
      DOUBLE PRECISION, INTENT(IN) :: U(NDIM), PAR(*)
      DOUBLE PRECISION, INTENT(OUT) :: F(NDIM)
      DOUBLE PRECISION, INTENT(INOUT) :: DFDU(NDIM,NDIM), DFDP(NDIM,*)
      DOUBLE PRECISION X, Y, A, B

      X = U(1)
      Y = U(2)
      B = PAR(1)
      A = PAR(2)
      F(1) = A - (B + 1.0D0)*X + X*X*Y
      F(2) = B*X - X*X*Y
      IF (IJAC == 0) RETURN
      DFDU(1,1) = -(B + 1.0D0) + 2.0D0*X*Y
      DFDU(1,2) = X*X
      DFDU(2,1) = B - 2.0D0*X*Y
      DFDU(2,2) = -X*X
      IF (IJAC == 1) RETURN
      DFDP(1,1) = -X
      DFDP(2,1) = X
      DFDP(1,2) = 1.0D0
      DFDP(2,2) = 0.0D0
      END SUBROUTINE FUNC

      SUBROUTINE STPNT(NDIM,U,PAR,T)
      IMPLICIT NONE
      INTEGER, INTENT(IN) :: NDIM
      DOUBLE PRECISION, INTENT(INOUT) :: U(NDIM), PAR(*)
      DOUBLE PRECISION, INTENT(IN) :: T
      PAR(1) = 0.5D0
      PAR(2) = 1.0D0
      U(1) = PAR(2)
      U(2) = PAR(1)/PAR(2)
      END SUBROUTINE STPNT

      SUBROUTINE BCND
      END SUBROUTINE BCND
      SUBROUTINE ICND
      END SUBROUTINE ICND
      SUBROUTINE FOPT
      END SUBROUTINE FOPT
      SUBROUTINE PVLS
      END SUBROUTINE PVLS
