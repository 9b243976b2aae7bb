"""The dynamics layer: analyses of an assembled structure without control (free vibration, static tip loads,
convergence with the number of terms)."""
