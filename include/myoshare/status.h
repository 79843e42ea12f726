/* myoshare/status.h — error codes and the error detail every fallible call fills.
 *
 * Ownership: struct myo_error is caller storage; the library writes into it and keeps nothing.
 * Strings from myo_status_str() are static.
 *
 * Convention (after SUNDIALS): MYO_OK is 0, codes a caller is expected to handle (bad input,
 * a limit) are positive, fatal ones (no memory, an internal fault) are negative. A solve that
 * ends infeasible is not an error: it is a result (enum myo_outcome in result.h).
 */
#ifndef MYOSHARE_STATUS_H
#define MYOSHARE_STATUS_H

#include <stdarg.h>

#ifdef __cplusplus
extern "C" {
#endif

#define MYO_STATUS_LIST(X)                                                                         \
    X(MYO_OK, 0, "success")                                                                        \
    X(MYO_E_INVALID, 1, "a request field failed validation")                                       \
    X(MYO_E_PARSE, 2, "the request is not well-formed JSON")                                       \
    X(MYO_E_LIMIT, 3, "the request exceeds a configured limit")                                    \
    X(MYO_E_UNSUPPORTED, 4, "the combination of options is not supported")                         \
    X(MYO_E_NOMEM, -1, "out of memory")                                                            \
    X(MYO_E_SOLVER, -2, "the optimizer failed internally")                                         \
    X(MYO_E_NUMERIC, -3, "a non-finite number was produced")                                       \
    X(MYO_E_INTERNAL, -4, "internal error")

enum myo_status {
#define MYO_X_ENUM(name, value, text) name = value,
    MYO_STATUS_LIST(MYO_X_ENUM)
#undef MYO_X_ENUM
};

/** Static description of a status code; never NULL. */
const char *myo_status_str(enum myo_status status);

#define MYO_ERROR_POINTER_MAX 96
#define MYO_ERROR_MESSAGE_MAX 160

/** One error: the code, the RFC 6901 JSON pointer of the bad input ("" for the whole
 *  document), and a human-readable message. */
struct myo_error {
    enum myo_status code;
    char pointer[MYO_ERROR_POINTER_MAX];
    char message[MYO_ERROR_MESSAGE_MAX];
};

#define MYO_ERROR_LIST_MAX 32

/** Validation reports every bad field it finds, up to MYO_ERROR_LIST_MAX; `truncated` says that
 *  more were found than kept. */
struct myo_error_list {
    int count;
    int truncated;
    struct myo_error items[MYO_ERROR_LIST_MAX];
};

/** Clears an error to MYO_OK with empty pointer and message. */
void myo_error_clear(struct myo_error *err);

/** Fills err (if not NULL) and returns code; message is printf-formatted and truncated to fit. */
enum myo_status myo_error_set(struct myo_error *err, enum myo_status code, const char *pointer,
                              const char *fmt, ...) __attribute__((format(printf, 4, 5)));

/** Appends one error to the list (dropping it and setting `truncated` when full). */
void myo_error_list_add(struct myo_error_list *list, enum myo_status code, const char *pointer,
                        const char *fmt, ...) __attribute__((format(printf, 4, 5)));

/** The same with a va_list, for callers that wrap it in their own printf-like helper. */
void myo_error_list_vadd(struct myo_error_list *list, enum myo_status code, const char *pointer,
                         const char *fmt, va_list ap) __attribute__((format(printf, 4, 0)));

#ifdef __cplusplus
}
#endif
#endif
