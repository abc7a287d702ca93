"""The paper's study: one learner, Fixed vs Extrapolation, local vs global sensing."""
