"""SPACAR-style verification of the nonlinear model against the analytic benchmark, and its text."""
