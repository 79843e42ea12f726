/* src/cli/sweep_cmd.h — `myoshare sweep`, the one command that lives in its own file. */
#ifndef MYO_CLI_SWEEP_CMD_H
#define MYO_CLI_SWEEP_CMD_H

/** The usage text of `myoshare sweep` (static). */
extern const char myo_cli_sweep_usage[];

/** Runs `myoshare sweep ARGS` (argv without "myoshare sweep"); returns the exit status: 0 the
 *  summary was printed (whatever the variants' statuses), 2 invalid input or usage, 1 any
 *  other failure. */
int myo_cli_sweep(int argc, char **argv);

#endif
