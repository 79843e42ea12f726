/* src/core/nlp.c — to be written in this change. */
