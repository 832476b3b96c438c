"""Motion of the nonlinear model: scenario files, loads in time, the stepper, the run and its result,
and writing a run's output folder."""
