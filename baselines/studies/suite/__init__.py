"""The task-suite study: learners beside the floor family and the ceiling, per task."""
