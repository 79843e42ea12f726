/* src/codec/codec.c — to be written in this change. */
