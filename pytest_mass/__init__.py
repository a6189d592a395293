"""pytest-mass: a verification-and-validation harness for Maritime Autonomous Surface Ships."""
