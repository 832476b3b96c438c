"""Linear analysis: the analytic Appendix A coefficients, eigenvalues against speed and the
characteristic speeds, and the finite-difference linearization of the nonlinear model."""
