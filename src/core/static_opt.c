/* src/core/static_opt.c — to be written in this change. */
