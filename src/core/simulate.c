/* src/core/simulate.c — to be written in this change. */
