!----------------------------------------------------------------------
!  cdpr.f90 : closed-loop planar 3-cable CDPR (AUTO-07p equation file)
!             model of /work/shared/MODEL.md ("made consistent")
!
!  NDIM = 4 : PD controller,  U = (x, y, xdot, ydot)
!  NDIM = 6 : PID controller, U = (x, y, xdot, ydot, Ix, Iy), I' = q - q_r
!
!  PAR(1) x_r    PAR(2) y_r    PAR(3) omega0
!  PAR(4) m      PAR(5) I (winder inertia)   PAR(6) R   PAR(7) b
!  PAR(8) xi     PAR(9) C_moy
!  PAR(12) = atan2(y_r, x_r) in degrees (set in PVLS; used by UZR to
!            mark where the 2-parameter stability boundary crosses rays)
!
!  Plant:   M(q) q'' + I J^T (Jdot q') + b q' = -J(q)^T Gamma,
!           M(q) = m I2 + I J^T J,  J rows u_k^T / R,
!           (Jdot q')_k = (|q'|^2 - (u_k.q')^2) / (R d_k)
!  Control: Gamma = Gamma_p + C_moy [1,1,1], Gamma_p = P v,
!           P = -pinv(J0^T) = A R / 1.5 (rows A_k R / 1.5),
!           M0 = m + 1.5 I / R^2, C0 = b, K0 = 1.5 C_moy / R
!    PD : v = (C0 - a1 M0) q' + (K0 - a0 M0) q + a0 M0 q_r,
!         a1 = 2 xi w0, a0 = w0^2
!    PID: v = (C0 - a2 M0) q' + (K0 - a1 M0) q + a1 M0 q_r - a0 M0 I,
!         g = xi w0, a2 = g + 2 xi w0, a1 = w0^2 + 2 xi w0 g, a0 = g w0^2
!
!  The right-hand side is written once, in complex arithmetic, so that
!  the Jacobians (JAC = 1) are exact complex-step derivatives.
!----------------------------------------------------------------------
      MODULE CDPR_RHS
      IMPLICIT NONE
      CONTAINS

      SUBROUTINE RHS(NDIM,U,PAR,F)
      INTEGER, INTENT(IN) :: NDIM
      COMPLEX(KIND=8), INTENT(IN) :: U(NDIM), PAR(9)
      COMPLEX(KIND=8), INTENT(OUT) :: F(NDIM)
      DOUBLE PRECISION, PARAMETER :: S32 = 0.8660254037844386D0
      DOUBLE PRECISION :: A(3,2)
      COMPLEX(KIND=8) :: Q(2), V(2), QR(2), XI2(2), W(2), G(3), RHSV(2)
      COMPLEX(KIND=8) :: UK(3,2), DK(3), JJ(3,2), JDQD(3), MM(2,2), DET
      COMPLEX(KIND=8) :: W0, RM, RI, RR, RB, XI, CM, M0, C0, K0
      COMPLEX(KIND=8) :: A0, A1, A2, GAM, V2
      INTEGER K, I, J

      A(1,1) =  S32 ; A(1,2) =  0.5D0
      A(2,1) = -S32 ; A(2,2) =  0.5D0
      A(3,1) = 0.0D0; A(3,2) = -1.0D0

      Q(1) = U(1);  Q(2) = U(2)
      V(1) = U(3);  V(2) = U(4)
      QR(1) = PAR(1); QR(2) = PAR(2)
      W0 = PAR(3); RM = PAR(4); RI = PAR(5); RR = PAR(6); RB = PAR(7)
      XI = PAR(8); CM = PAR(9)

      M0 = RM + 1.5D0*RI/(RR*RR)
      C0 = RB
      K0 = 1.5D0*CM/RR

      ! geometry
      V2 = V(1)*V(1) + V(2)*V(2)
      DO K = 1, 3
         DK(K) = SQRT((Q(1)-A(K,1))**2 + (Q(2)-A(K,2))**2)
         UK(K,1) = (Q(1)-A(K,1))/DK(K)
         UK(K,2) = (Q(2)-A(K,2))/DK(K)
         JJ(K,1) = UK(K,1)/RR
         JJ(K,2) = UK(K,2)/RR
         JDQD(K) = (V2 - (UK(K,1)*V(1) + UK(K,2)*V(2))**2)/(RR*DK(K))
      ENDDO

      ! controller: W = v (2-vector), Gamma = P W + C_moy
      IF (NDIM == 4) THEN
         A1 = 2.0D0*XI*W0
         A0 = W0*W0
         DO I = 1, 2
            W(I) = (C0 - A1*M0)*V(I) + (K0 - A0*M0)*Q(I) + A0*M0*QR(I)
         ENDDO
      ELSE
         XI2(1) = U(5); XI2(2) = U(6)
         GAM = XI*W0
         A2 = GAM + 2.0D0*XI*W0
         A1 = W0*W0 + 2.0D0*XI*W0*GAM
         A0 = GAM*W0*W0
         DO I = 1, 2
            W(I) = (C0 - A2*M0)*V(I) + (K0 - A1*M0)*Q(I)              &
     &           + A1*M0*QR(I) - A0*M0*XI2(I)
         ENDDO
      ENDIF
      DO K = 1, 3
         G(K) = (A(K,1)*W(1) + A(K,2)*W(2))*RR/1.5D0 + CM
      ENDDO

      ! plant: M q'' = -J^T Gamma - I J^T Jdot q' - b q'
      DO I = 1, 2
         RHSV(I) = -RB*V(I)
         DO K = 1, 3
            RHSV(I) = RHSV(I) - JJ(K,I)*(G(K) + RI*JDQD(K))
         ENDDO
         DO J = 1, 2
            MM(I,J) = 0.0D0
            DO K = 1, 3
               MM(I,J) = MM(I,J) + RI*JJ(K,I)*JJ(K,J)
            ENDDO
         ENDDO
         MM(I,I) = MM(I,I) + RM
      ENDDO
      DET = MM(1,1)*MM(2,2) - MM(1,2)*MM(2,1)
      F(1) = V(1)
      F(2) = V(2)
      F(3) = ( MM(2,2)*RHSV(1) - MM(1,2)*RHSV(2))/DET
      F(4) = (-MM(2,1)*RHSV(1) + MM(1,1)*RHSV(2))/DET
      IF (NDIM == 6) THEN
         F(5) = Q(1) - QR(1)
         F(6) = Q(2) - QR(2)
      ENDIF
      END SUBROUTINE RHS
      END MODULE CDPR_RHS

      SUBROUTINE FUNC(NDIM,U,ICP,PAR,IJAC,F,DFDU,DFDP)
      USE CDPR_RHS
      IMPLICIT NONE
      INTEGER, INTENT(IN) :: NDIM, ICP(*), IJAC
      DOUBLE PRECISION, INTENT(IN) :: U(NDIM), PAR(*)
      DOUBLE PRECISION, INTENT(OUT) :: F(NDIM)
      DOUBLE PRECISION, INTENT(INOUT) :: DFDU(NDIM,NDIM), DFDP(NDIM,*)
      DOUBLE PRECISION, PARAMETER :: H = 1.0D-30
      COMPLEX(KIND=8) :: CU(NDIM), CP(9), CF(NDIM)
      INTEGER J

      CU = DCMPLX(U(1:NDIM), 0.0D0)
      CP = DCMPLX(PAR(1:9), 0.0D0)
      CALL RHS(NDIM,CU,CP,CF)
      F = DBLE(CF)
      IF (IJAC == 0) RETURN
      DO J = 1, NDIM           ! complex-step: exact to rounding
         CU(J) = DCMPLX(U(J), H)
         CALL RHS(NDIM,CU,CP,CF)
         DFDU(:,J) = AIMAG(CF)/H
         CU(J) = DCMPLX(U(J), 0.0D0)
      ENDDO
      IF (IJAC == 1) RETURN
      DO J = 1, 9
         CP(J) = DCMPLX(PAR(J), H)
         CALL RHS(NDIM,CU,CP,CF)
         DFDP(:,J) = AIMAG(CF)/H
         CP(J) = DCMPLX(PAR(J), 0.0D0)
      ENDDO
      END SUBROUTINE FUNC

      SUBROUTINE STPNT(NDIM,U,PAR,T)
      IMPLICIT NONE
      INTEGER, INTENT(IN) :: NDIM
      DOUBLE PRECISION, INTENT(INOUT) :: U(NDIM), PAR(*)
      DOUBLE PRECISION, INTENT(IN) :: T
      ! centre of the workspace, q_r = 0: the equilibrium is U = 0
      PAR(1) = 0.0D0
      PAR(2) = 0.0D0
      IF (NDIM == 4) THEN
         PAR(3) = 0.8D0          ! PD study omega0
      ELSE
         PAR(3) = 0.5D0          ! PID study omega0
      ENDIF
      PAR(4) = 1.0D0             ! m      [kg]
      PAR(5) = 50.0D-6           ! I      [kg m^2]
      PAR(6) = 0.05D0            ! R      [m]
      PAR(7) = 0.7D0             ! b      [N/(m/s)]
      PAR(8) = 0.7D0             ! xi     [-]
      PAR(9) = 0.05D0            ! C_moy  [N m]
      PAR(12) = 0.0D0
      U(1:NDIM) = 0.0D0
      END SUBROUTINE STPNT

      SUBROUTINE PVLS(NDIM,U,PAR)
      IMPLICIT NONE
      INTEGER, INTENT(IN) :: NDIM
      DOUBLE PRECISION, INTENT(IN) :: U(NDIM)
      DOUBLE PRECISION, INTENT(INOUT) :: PAR(*)
      DOUBLE PRECISION, PARAMETER :: RAD2DEG = 57.29577951308232D0
      PAR(12) = ATAN2(PAR(2), PAR(1))*RAD2DEG
      END SUBROUTINE PVLS

      SUBROUTINE BCND
      END SUBROUTINE BCND
      SUBROUTINE ICND
      END SUBROUTINE ICND
      SUBROUTINE FOPT
      END SUBROUTINE FOPT
