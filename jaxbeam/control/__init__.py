"""The control layer: piezoelectric feedback (proportional, velocity), the closed loop (full and reduced),
LQR and the impulse response of an assembled structure."""
