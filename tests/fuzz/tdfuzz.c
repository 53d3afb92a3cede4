/* tdfuzz: one fuzzing harness for tdsim's input readers, built two ways.
 *
 *   make fuzz      afl-clang-fast / afl-gcc-fast build (build/fuzz/tdfuzz-afl): afl-fuzz runs it
 *                  as  tdfuzz-afl READER FILE  on each input it makes (see `make fuzz-run`).
 *   make check     the normal compiler (with SAN=1 the sanitizers) builds it as a smoke test:
 *                  tdfuzz --smoke CORPUS_DIR WORK_DIR  reads every corpus file and a fixed set of
 *                  deterministic mutations of each, every one in a child process under a time
 *                  limit, and fails on a crash, a hang or a broken invariant.
 *
 * READER is the subdirectory of the corpus: cfg (cfg_load on the real registry, then the
 * cylinder check), csv (csv_read), compressor / turbine (tcmap_load of that kind), nasa7
 * (thermo_read_nasa7), table (table_read), trace / points (meas_read of a trace or a points
 * file for a one-cylinder engine: the indicating-system export and the test-bed table), lift
 * (valve_table_read: a valve-lift table), injtable (inj_table_read as a rate and as a pressure
 * table, and a law on it), fuels (thermo_fuel_find in a fuel table).  The invariants checked on every input, beyond "no crash, no hang":
 * a reader returns TD_OK, or an error status with a non-empty message that has no control
 * bytes (file content quoted in messages must be escaped); a failing cfg_load hands back no
 * cfg object.  A broken invariant aborts, which afl-fuzz records as a crash.
 */
#include "tdsim/calfit.h"
#include "tdsim/cfg.h"
#include "tdsim/csv.h"
#include "tdsim/error.h"
#include "tdsim/meas.h"
#include "tdsim/sweep.h"
#include "tdsim/table.h"
#include "tdsim/tcmap.h"
#include "tdsim/inj.h"
#include "tdsim/thermo.h"
#include "tdsim/valve.h"

#include <dirent.h>
#include <errno.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#define SMOKE_MUTATIONS 24     /* mutations per corpus file */
#define SMOKE_TIME_LIMIT_S 10  /* per input: far above the few ms a reader takes (sanitizers) */
#define SMOKE_MAX_INPUT 65536  /* corpus files larger than this are read only as they are */

/* Abort (a crash for afl-fuzz) with a note on stderr. */
static void broken(const char *reader, const char *what, const char *msg)
{
    fprintf(stderr, "tdfuzz %s: invariant broken: %s: '%s'\n", reader, what, msg);
    abort();
}

/* The invariants of a reader's result. */
static void check_result(const char *reader, td_status st, const td_error *err)
{
    if (st == TD_OK)
        return;
    if (st < TD_OK || st > TD_ERR_INTERRUPTED)
        broken(reader, "status out of range", "");
    if (!err->msg[0])
        broken(reader, "error without a message", "");
    for (const unsigned char *p = (const unsigned char *)err->msg; *p; p++)
        if (*p < 0x20 || *p == 0x7f)
            broken(reader, "unescaped control byte in the message", err->msg);
}

/* Run one reader on one file; returns 0, or -1 for an unknown reader. */
static int run_reader(const char *reader, const char *path)
{
    td_error err;
    td_error_clear(&err);
    td_status st;
    if (strcmp(reader, "cfg") == 0) {
        param_registry reg;
        calfit_case_registry(&reg); /* every section a case file may have */
        calfit_case *P = calloc(1, sizeof *P);
        if (!P)
            return 0;
        cfg *c = (cfg *)P; /* cfg_load must reset it */
        const char *sets[] = {"case.description=fuzz"};
        st = cfg_load(path, sets, 1, P, reg.b, reg.n, &c, &err);
        if (st != TD_OK && c != NULL)
            broken(reader, "a failed load returned a cfg", err.msg);
        if (st == TD_OK)
            st = cfg_check_cylinders(c, P, "engine.cylinders", &err);
        check_result(reader, st, &err);
        cfg_free(c);
        free(P);
    } else if (strcmp(reader, "csv") == 0) {
        csv_table t;
        st = csv_read(path, &t, &err);
        if (st == TD_OK) {
            /* touch every cell the way the readers do */
            for (size_t r = 0; r < t.nrows; r++)
                for (size_t k = 0; k < t.ncols; k++) {
                    double v;
                    td_error e2;
                    check_result(reader, csv_double(&t, r, (int)k, &v, &e2), &e2);
                }
        }
        check_result(reader, st, &err);
        csv_free(&t);
    } else if (strcmp(reader, "compressor") == 0 || strcmp(reader, "turbine") == 0) {
        tcmap *m = NULL;
        st = tcmap_load(path, reader[0] == 'c' ? TCMAP_COMPRESSOR : TCMAP_TURBINE, &m, &err);
        if (st == TD_OK) {
            /* evaluate across and beyond the map: no NaN may come out */
            double lo, hi;
            tcmap_speed_range(m, &lo, &hi);
            for (int i = 0; i < 7; i++)
                for (int j = 0; j < 7; j++) {
                    double flow, eta;
                    const double sp = lo + (hi - lo) * (i - 1) / 4.0, pr = 0.8 + 0.6 * j;
                    tcmap_eval(m, sp, pr, &flow, &eta);
                    if (flow != flow || eta != eta || flow < 0)
                        broken(reader, "tcmap_eval gave NaN or a negative flow", path);
                }
        }
        check_result(reader, st, &err);
        tcmap_free(m);
    } else if (strcmp(reader, "table") == 0) {
        table t;
        st = table_read(path, &t, &err);
        if (st == TD_OK && (t.nrows == 0 || t.ncols == 0))
            broken(reader, "a table without cells", path);
        check_result(reader, st, &err);
        table_free(&t);
    } else if (strcmp(reader, "trace") == 0 || strcmp(reader, "points") == 0) {
        meas_case *P = calloc(1, sizeof *P);
        if (!P)
            return 0;
        param_registry reg;
        meas_case_registry(&reg);
        param_set_defaults(P, reg.b, reg.n);
        P->sc.c.model.engine.n_cyl = 1;
        meas_params *m = &P->meas[0];
        snprintf(m->name, sizeof m->name, "fuzz");
        snprintf(m->file, sizeof m->file, "%s", path);
        m->kind = reader[0] == 't' ? MEAS_TRACE : MEAS_POINTS;
        meas_data d;
        st = meas_read(m, &P->sc.c, NULL, &d, &err);
        if (st == TD_OK && m->kind == MEAS_TRACE && (d.trace.n < 16 || d.trace.ncycles < 1))
            broken(reader, "a trace without a cycle", path);
        if (st == TD_OK)
            meas_free(&d);
        check_result(reader, st, &err);
        free(P);
    } else if (strcmp(reader, "lift") == 0) {
        valve_table t;
        st = valve_table_read(path, &t, &err);
        if (st == TD_OK) {
            /* the interpolant over the whole table: finite and never negative */
            valve v = {.open = t.angle[t.first] + 2 * 3.14159265358979, .diameter = 0.03,
                       .cd = 0.65, .count = 1, .port_area = 7e-4};
            v.dur = t.angle[t.last] - t.angle[t.first];
            v.table = &t;
            v.table_open = t.angle[t.first];
            for (int i = 0; i <= 64; i++) {
                const double L = valve_lift(&v, v.open + v.dur * i / 64.5);
                if (!(L >= 0 && L < 1e3))
                    broken(reader, "a lift table's interpolant is negative or not finite", path);
            }
            valve_table_free(&t);
        }
        check_result(reader, st, &err);
    } else if (strcmp(reader, "injtable") == 0) {
        for (int kind = 0; kind < 2; kind++) {
            inj_table t;
            td_error_clear(&err);
            st = inj_table_read(path, kind, &t, &err);
            if (st == TD_OK) {
                /* a law on it integrates to its mass at its end */
                const injector_params ip = {.law = kind ? INJ_LAW_ORIFICE : INJ_LAW_RATE_TABLE,
                                            .holes = 3, .hole_d = 2.5e-4, .cd = 0.7};
                inj_law l;
                inj_law_init(&l, &ip, 0.25, 835, kind ? &t : NULL, kind ? NULL : &t);
                inj_event e = {.mass = 3.1e-5, .active = 1};
                double dpm, Mi, rate;
                inj_law_start(&l, e.mass, 4e6, 157, &e.dur, &e.dp, &dpm);
                inj_law_eval(&l, &e, e.dur, 157, &Mi, &rate);
                if (!(e.dur > 0) || Mi != Mi || rate != rate)
                    broken(reader, "an injection table's law has no duration or gives NaN", path);
                inj_table_free(&t);
            }
            check_result(reader, st, &err);
        }
    } else if (strcmp(reader, "fuels") == 0) {
        static const char *const names[] = {"diesel", "dme", "x"};
        for (int i = 0; i < 3; i++) {
            thermo_fuel f;
            td_error_clear(&err);
            st = thermo_fuel_find(path, names[i], &f, &err);
            if (st == TD_OK && thermo_fuel_check(&f, &err) != TD_OK)
                broken(reader, "a fuel the table lookup accepted fails its check", err.msg);
            check_result(reader, st, &err);
        }
    } else if (strcmp(reader, "nasa7") == 0) {
        thermo_nasa7 sp[THERMO_NSPECIES];
        st = thermo_read_nasa7(path, sp, &err);
        check_result(reader, st, &err);
    } else {
        return -1;
    }
    return 0;
}

/* --- the smoke pass ----------------------------------------------------------------------- */

/* A deterministic generator (splitmix64): the same mutations on every machine and run. */
static uint64_t next_random(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* Mutation k of data (len bytes) into out (capacity cap); returns the new length.  The kinds
 * follow afl's deterministic stages and its havoc: flip a bit, set an "interesting" byte,
 * delete, duplicate or insert a block, truncate, splice in tokens the readers care about. */
static size_t mutate(const unsigned char *data, size_t len, unsigned char *out, size_t cap,
                     uint64_t seed)
{
    static const char *const tokens[] = {"\n", "=", "[", "]", ";", ",", "#", "include = ",
                                         "_cyl7", "0x8C", "nan", "-1e999", "\r\n", "\t", "\0",
                                         "1e308", "-", ":", ".", "\xef\xbb\xbf"};
    static const unsigned char interesting[] = {0, 1, 0x7f, 0x80, 0xff, '\n', '\r', ' ', '0'};
    uint64_t s = seed;
    size_t n = len < cap ? len : cap;
    memcpy(out, data, n);
    const int rounds = 1 + (int)(next_random(&s) % 4);
    for (int r = 0; r < rounds; r++) {
        const uint64_t x = next_random(&s);
        const size_t at = n ? (size_t)(next_random(&s) % n) : 0;
        switch (x % 7) {
        case 0: /* flip a bit */
            if (n)
                out[at] ^= (unsigned char)(1u << (next_random(&s) % 8));
            break;
        case 1: /* an interesting byte */
            if (n)
                out[at] = interesting[next_random(&s) % sizeof interesting];
            break;
        case 2: { /* delete a block */
            size_t k = n ? 1 + (size_t)(next_random(&s) % 16) : 0;
            if (at + k > n)
                k = n - at;
            memmove(out + at, out + at + k, n - at - k);
            n -= k;
            break;
        }
        case 3: { /* duplicate a block */
            size_t k = 1 + (size_t)(next_random(&s) % 64);
            if (at + k > n)
                k = n - at;
            if (n + k <= cap) {
                memmove(out + at + k, out + at, n - at);
                n += k;
            }
            break;
        }
        case 4: /* truncate */
            n = at;
            break;
        case 5: { /* insert a token */
            const size_t which = (size_t)(next_random(&s) % (sizeof tokens / sizeof tokens[0]));
            const size_t k = tokens[which][0] ? strlen(tokens[which]) : 1;
            if (n + k <= cap) {
                memmove(out + at + k, out + at, n - at);
                memcpy(out + at, tokens[which], k);
                n += k;
            }
            break;
        }
        default: { /* a long run of one byte (long lines, long values) */
            const size_t k = 200 + (size_t)(next_random(&s) % 5000);
            if (n + k <= cap) {
                memmove(out + at + k, out + at, n - at);
                memset(out + at, next_random(&s) % 2 ? 'x' : ',', k);
                n += k;
            }
            break;
        }
        }
    }
    return n;
}

/* Run the reader on path in a child under the time limit; returns 0 if it ended normally. */
static int smoke_one(const char *reader, const char *path, const char *shown)
{
    fflush(NULL);
    pid_t pid = fork();
    if (pid < 0) {
        fprintf(stderr, "tdfuzz: fork: %s\n", strerror(errno));
        return -1;
    }
    if (pid == 0) {
        alarm(SMOKE_TIME_LIMIT_S);
        run_reader(reader, path);
        _exit(0);
    }
    int status;
    while (waitpid(pid, &status, 0) < 0)
        if (errno != EINTR)
            return -1;
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0)
        return 0;
    if (WIFSIGNALED(status) && WTERMSIG(status) == SIGALRM)
        fprintf(stderr, "tdfuzz: HANG (over %d s): %s on %s\n", SMOKE_TIME_LIMIT_S, reader,
                shown);
    else if (WIFSIGNALED(status))
        fprintf(stderr, "tdfuzz: CRASH (signal %d): %s on %s\n", WTERMSIG(status), reader, shown);
    else
        fprintf(stderr, "tdfuzz: FAILED (exit %d): %s on %s\n", WEXITSTATUS(status), reader,
                shown);
    return -1;
}

/* Read a whole file into a new buffer (at most max bytes); NULL on failure. */
static unsigned char *slurp(const char *path, size_t max, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    unsigned char *buf = malloc(max);
    *len = buf ? fread(buf, 1, max, f) : 0;
    fclose(f);
    return buf;
}

/* Every reader's corpus (corpus/READER/ *) and its mutations, written under work/READER/ so
 * that relative includes resolve as from the corpus (same depth below the project root). */
static int smoke(const char *corpus, const char *work)
{
    static const char *const readers[] = {"cfg",   "csv",   "compressor", "turbine", "nasa7",
                                          "table", "trace", "points",     "lift",    "injtable",
                                          "fuels"};
    const size_t cap = SMOKE_MAX_INPUT + 8192;
    unsigned char *mut = malloc(cap);
    int failed = 0, inputs = 0;
    if (!mut)
        return 1;
    mkdir(work, 0777);
    for (size_t r = 0; r < sizeof readers / sizeof readers[0]; r++) {
        char dir[1024], wdir[1024];
        snprintf(dir, sizeof dir, "%s/%s", corpus, readers[r]);
        snprintf(wdir, sizeof wdir, "%s/%s", work, readers[r]);
        mkdir(wdir, 0777);
        DIR *d = opendir(dir);
        if (!d) {
            fprintf(stderr, "tdfuzz: no corpus %s\n", dir);
            failed++;
            continue;
        }
        /* readdir order differs between file systems: sort the names */
        char *names[512];
        int nn = 0;
        for (struct dirent *e; (e = readdir(d)) && nn < 512;)
            if (e->d_name[0] != '.')
                names[nn++] = strdup(e->d_name);
        closedir(d);
        for (int i = 1; i < nn; i++)
            for (int j = i; j > 0 && strcmp(names[j - 1], names[j]) > 0; j--) {
                char *t = names[j];
                names[j] = names[j - 1];
                names[j - 1] = t;
            }
        for (int i = 0; i < nn; i++) {
            char path[2048], mpath[2048];
            snprintf(path, sizeof path, "%s/%s", dir, names[i]);
            failed += smoke_one(readers[r], path, path) != 0;
            inputs++;
            size_t len = 0;
            unsigned char *data = slurp(path, SMOKE_MAX_INPUT, &len);
            if (!data) {
                free(names[i]);
                continue;
            }
            for (int k = 0; k < SMOKE_MUTATIONS; k++) {
                uint64_t seed = 0x7d5e1ull * (uint64_t)(i + 1) + (uint64_t)k * 0x10001ull + r;
                size_t n = mutate(data, len, mut, cap, seed);
                snprintf(mpath, sizeof mpath, "%s/%s.m%02d", wdir, names[i], k);
                FILE *f = fopen(mpath, "wb");
                if (!f || fwrite(mut, 1, n, f) != n || fclose(f) != 0) {
                    fprintf(stderr, "tdfuzz: cannot write %s\n", mpath);
                    failed++;
                    continue;
                }
                char shown[4200];
                snprintf(shown, sizeof shown, "%s (mutation %d of %s)", mpath, k, path);
                failed += smoke_one(readers[r], mpath, shown) != 0;
                inputs++;
                remove(mpath);
            }
            free(data);
            free(names[i]);
        }
    }
    free(mut);
    printf("tdfuzz smoke: %d inputs, %d failed\n", inputs, failed);
    return failed != 0;
}

int main(int argc, char **argv)
{
    if (argc == 4 && strcmp(argv[1], "--smoke") == 0)
        return smoke(argv[2], argv[3]);
    if (argc == 3) {
        if (run_reader(argv[1], argv[2]) == 0)
            return 0;
    }
    fprintf(stderr, "usage: tdfuzz cfg|csv|compressor|turbine|nasa7|table|trace|points|lift|"
                    "injtable|fuels FILE\n"
                    "       tdfuzz --smoke CORPUS_DIR WORK_DIR\n");
    return 2;
}
