/* src/core/solve.c — to be written in this change. */
