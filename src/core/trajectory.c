/* src/core/trajectory.c — to be written in this change. */
