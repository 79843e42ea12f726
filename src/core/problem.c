/* src/core/problem.c — to be written in this change. */
