"""Every matplotlib figure: eigenvalues against speed, trajectories, the verification report's plots.
Each module draws from results the layers below computed; nothing below imports this layer."""
