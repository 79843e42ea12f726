/* src/core/collocation.c — to be written in this change. */
