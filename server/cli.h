/*
 * cli.h - the evtorque commands (DESIGN.md "The contract"): each takes argc/argv after the
 * command name, prints JSON on stdout, errors as {"error": ...} on stderr, and returns the
 * exit code (0 ok, 2 bad input, 1 internal failure).
 * Thread-safety: single-threaded process entry points.
 */
#ifndef CLI_H
#define CLI_H

int cli_cycles(int argc, char **argv);
int cli_presets(int argc, char **argv);
int cli_simulate(int argc, char **argv);
int cli_batch(int argc, char **argv);
int cli_size(int argc, char **argv);
/* Print a usage error (fmt has one %s for arg) as a JSON error; returns 2. */
int cli_usage_error(const char *fmt, const char *arg);
int cli_perf(int argc, char **argv);
int cli_losses(int argc, char **argv);
int cli_map(int argc, char **argv);
int cli_schema(int argc, char **argv);
/* Report an unknown command as a JSON error; returns 2. */
int cli_unknown_command(const char *name);

#endif
