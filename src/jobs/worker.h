/* src/jobs/worker.h — the worker process and the pipe protocol it speaks with the pool.
 *
 * Ownership: frames parsed by myo_frame_parse() point into the caller's buffer. Nothing here
 * keeps a pointer after returning.
 *
 * A frame is a 4-byte big-endian length L, then L bytes: a 1-byte type and L - 1 bytes of
 * payload. Types and payloads:
 *   parent -> worker   'J' job     8-byte big-endian serial, then the canonical request JSON
 *                      'C' cancel  8-byte serial of the job to cancel (ignored if not current)
 *   worker -> parent   'H' hello   empty: the worker is ready for a job
 *                      'P' progress  one myo_codec_encode_progress() object
 *                      'R' result  1-byte enum myo_outcome, then the result JSON (SPEC §3)
 *                      'E' error   a message: the job produced no result (it should not happen:
 *                                  the parent validated the request)
 * One job at a time: after 'J' the worker sends any number of 'P' and exactly one 'R' or 'E'.
 */
#ifndef MYO_JOBS_WORKER_H
#define MYO_JOBS_WORKER_H

#include <stddef.h>
#include <stdint.h>

#define MYO_FRAME_HEADER 5
/* The largest frame either side accepts: a result of 200001 samples of three muscles is
 * ~90 MB of JSON. */
#define MYO_FRAME_MAX ((size_t)256 << 20)

enum myo_frame_type {
    MYO_FRAME_JOB = 'J',
    MYO_FRAME_CANCEL = 'C',
    MYO_FRAME_HELLO = 'H',
    MYO_FRAME_PROGRESS = 'P',
    MYO_FRAME_RESULT = 'R',
    MYO_FRAME_ERROR = 'E',
};

struct myo_frame {
    int type;
    const unsigned char *payload;
    size_t len;
};

/** Parses one frame at the start of buf. Returns the bytes it occupies (> 0), 0 when buf holds
 *  only part of a frame, or -1 when the bytes cannot be a frame (length 0 or above
 *  MYO_FRAME_MAX, unknown type). */
long myo_frame_parse(const unsigned char *buf, size_t len, struct myo_frame *frame);

/** Writes the 5-byte header of a frame of the given type and payload length. */
void myo_frame_header(unsigned char header[MYO_FRAME_HEADER], int type, size_t payload_len);

void myo_put_u64(unsigned char out[8], uint64_t v);
uint64_t myo_get_u64(const unsigned char in[8]);

/** The worker process: reads frames from in_fd, solves each job with myo_solve() and writes
 *  frames to out_fd, until in_fd reaches end of file (the daemon closed the pipe or died).
 *  Returns 0 then, 1 on a protocol or I/O error. Runs single-threaded in its own process. */
int myo_worker_main(int in_fd, int out_fd);

#endif
