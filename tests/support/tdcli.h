/* Test helper: run the command line in-process (cli_main) with its standard output and error
 * captured, and look for text in them. */
#ifndef TDCLI_H
#define TDCLI_H

typedef struct cli_res {
    int rc;           /* the exit status */
    char out[16384];  /* standard output */
    char err[16384];  /* standard error */
} cli_res;

/* Run cli_main on argv[0..argc-1] (argv[0] is the program name). */
void cli_run(cli_res *r, int argc, const char **argv);

/* Fail the test unless needle is in hay. */
void assert_contains(const char *hay, const char *needle);

#define RUN(r, ...)                                                                                \
    do {                                                                                           \
        const char *argv_[] = {"tdsim", __VA_ARGS__};                                              \
        cli_run(r, (int)(sizeof argv_ / sizeof argv_[0]), argv_);                                  \
    } while (0)

#endif
