!----------------------------------------------------------------------
!  lor.f90 : Lorenz system (AUTO-07p equation file)
!     x' = s (y - x)
!     y' = r x - y - x z
!     z' = x y - beta z
!  PAR(1) = r (continuation parameter), PAR(2) = s = 10, PAR(3) = beta = 8/3
!  Trivial branch: BP at r = 1. Nontrivial branch: Hopf at
!  r = s (s + beta + 3) / (s - beta - 1) = 470/19.
!----------------------------------------------------------------------
      SUBROUTINE FUNC(NDIM,U,ICP,PAR,IJAC,F,DFDU,DFDP)
      IMPLICIT NONE
      INTEGER, INTENT(IN) :: NDIM, ICP(*), IJAC
      DOUBLE PRECISION, INTENT(IN) :: U(NDIM), PAR(*)
      DOUBLE PRECISION, INTENT(OUT) :: F(NDIM)
      DOUBLE PRECISION, INTENT(INOUT) :: DFDU(NDIM,NDIM), DFDP(NDIM,*)
      DOUBLE PRECISION X, Y, Z, R, S, BE

      X = U(1)
      Y = U(2)
      Z = U(3)
      R = PAR(1)
      S = PAR(2)
      BE = PAR(3)
      F(1) = S*(Y - X)
      F(2) = R*X - Y - X*Z
      F(3) = X*Y - BE*Z
      IF (IJAC == 0) RETURN
      DFDU(1,1) = -S
      DFDU(1,2) = S
      DFDU(1,3) = 0.0D0
      DFDU(2,1) = R - Z
      DFDU(2,2) = -1.0D0
      DFDU(2,3) = -X
      DFDU(3,1) = Y
      DFDU(3,2) = X
      DFDU(3,3) = -BE
      IF (IJAC == 1) RETURN
      DFDP(1,1) = 0.0D0
      DFDP(2,1) = X
      DFDP(3,1) = 0.0D0
      DFDP(1,2) = Y - X
      DFDP(2,2) = 0.0D0
      DFDP(3,2) = 0.0D0
      DFDP(1,3) = 0.0D0
      DFDP(2,3) = 0.0D0
      DFDP(3,3) = -Z
      END SUBROUTINE FUNC

      SUBROUTINE STPNT(NDIM,U,PAR,T)
      IMPLICIT NONE
      INTEGER, INTENT(IN) :: NDIM
      DOUBLE PRECISION, INTENT(INOUT) :: U(NDIM), PAR(*)
      DOUBLE PRECISION, INTENT(IN) :: T
      PAR(1) = 0.0D0
      PAR(2) = 10.0D0
      PAR(3) = 8.0D0/3.0D0
      U(1) = 0.0D0
      U(2) = 0.0D0
      U(3) = 0.0D0
      END SUBROUTINE STPNT

      SUBROUTINE BCND
      END SUBROUTINE BCND
      SUBROUTINE ICND
      END SUBROUTINE ICND
      SUBROUTINE FOPT
      END SUBROUTINE FOPT
      SUBROUTINE PVLS
      END SUBROUTINE PVLS
