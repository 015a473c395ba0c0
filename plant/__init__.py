"""The RLED 2-link arm: dynamics, DC motors, robust controller, sensing and simulation."""
