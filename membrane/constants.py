"""Physical constants the package shares (light: no compiler, no numpy)."""

GRAVITY = 9.80665  # m/s^2, standard gravity (ISO 80000-3): a mass's weight, F = m g
PAPER_GRAVITY = 9.81  # m/s^2, the source paper's g (its masses' weights; its figures' checks)
