/* src/model/status.c — status strings and error helpers (see myoshare/status.h). */
#include "myoshare/status.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

const char *myo_status_str(enum myo_status status)
{
    switch (status) {
#define MYO_X_CASE(name, value, text)                                                              \
    case name:                                                                                     \
        return text;
        MYO_STATUS_LIST(MYO_X_CASE)
#undef MYO_X_CASE
    }
    return "unknown status";
}

void myo_error_clear(struct myo_error *err)
{
    if (err == NULL)
        return;
    err->code = MYO_OK;
    err->pointer[0] = '\0';
    err->message[0] = '\0';
}

static void fill(struct myo_error *e, enum myo_status code, const char *pointer, const char *fmt,
                 va_list ap)
{
    e->code = code;
    snprintf(e->pointer, sizeof e->pointer, "%s", pointer != NULL ? pointer : "");
    vsnprintf(e->message, sizeof e->message, fmt, ap);
}

enum myo_status myo_error_set(struct myo_error *err, enum myo_status code, const char *pointer,
                              const char *fmt, ...)
{
    if (err != NULL) {
        va_list ap;
        va_start(ap, fmt);
        fill(err, code, pointer, fmt, ap);
        va_end(ap);
    }
    return code;
}

void myo_error_list_vadd(struct myo_error_list *list, enum myo_status code, const char *pointer,
                         const char *fmt, va_list ap)
{
    if (list == NULL)
        return;
    if (list->count >= MYO_ERROR_LIST_MAX) {
        list->truncated = 1;
        return;
    }
    fill(&list->items[list->count++], code, pointer, fmt, ap);
}

void myo_error_list_add(struct myo_error_list *list, enum myo_status code, const char *pointer,
                        const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    myo_error_list_vadd(list, code, pointer, fmt, ap);
    va_end(ap);
}
