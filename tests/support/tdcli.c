/* Test helper: the command line in-process (see tdcli.h). */
#include "tdtest.h"
#include "tdcli.h"

#include "tdsim/cli.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void slurp(FILE *f, char *buf, size_t n)
{
    rewind(f);
    const size_t got = fread(buf, 1, n - 1, f);
    buf[got] = '\0';
    fclose(f);
}

void cli_run(cli_res *r, int argc, const char **argv)
{
    FILE *o = tmpfile(), *e = tmpfile();
    assert_non_null(o);
    assert_non_null(e);
    char *args[64];
    assert_true(argc < 64);
    for (int i = 0; i < argc; i++)
        assert_non_null(args[i] = strdup(argv[i]));
    args[argc] = NULL;
    r->rc = cli_main(argc, args, NULL, o, e);
    for (int i = 0; i < argc; i++)
        free(args[i]);
    slurp(o, r->out, sizeof r->out);
    slurp(e, r->err, sizeof r->err);
}

void assert_contains(const char *hay, const char *needle)
{
    if (!strstr(hay, needle))
        fail_msg("expected to find\n  %s\nin\n  %s", needle, hay);
}
