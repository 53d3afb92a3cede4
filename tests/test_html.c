/* report.html in a real browser: Debian's chromium, headless, renders the page of a comparison
 * (a motored DI trace the model made, two steady points) to a PNG, which must not be blank (it
 * is decoded with libpng: enough pixels that are not the white background, the figures' line
 * colours among them), and reports through the page's own script, in the title of the
 * dumped DOM, that every image in it decoded.  CI installs chromium (scripts/install_deps.sh),
 * so there the test runs; on a developer machine without chromium (or gnuplot, which draws the
 * figures) it is skipped with a message saying so.  The page is also checked without a
 * browser: self-contained (no external reference), its text escaped. */
#include "tdtest.h"
#include "tdcase.h"

#include "tdsim/cli.h"
#include "tdsim/html.h"
#include "tdsim/units.h"

#include <png.h>

#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#define BROWSER_LIMIT_S 180 /* a guard against a hung browser, not a speed requirement */

static char dir[64];
static char root[1024];
static char out_dir[600];
static char diag_dir[600];

/* An executable named name on PATH into buf; 0 if there is none. */
static int find_program(const char *name, char *buf, size_t n)
{
    const char *path = getenv("PATH");
    if (!path)
        path = "/usr/local/bin:/usr/bin:/bin";
    for (const char *p = path;;) {
        const char *e = strchr(p, ':');
        const size_t len = e ? (size_t)(e - p) : strlen(p);
        snprintf(buf, n, "%.*s/%s", (int)len, p, name);
        if (len && access(buf, X_OK) == 0)
            return 1;
        if (!e)
            return 0;
        p = e + 1;
    }
}

typedef struct sample_buf {
    double theta[4096], p[4096];
    int n, row, pn;
    double ptheta[4096], pp[4096];
} sample_buf;

static td_status on_sample(void *ctx, const record_sample *s, td_error *err)
{
    (void)err;
    sample_buf *b = ctx;
    if (s->cycle != b->row) {
        memcpy(b->ptheta, b->theta, sizeof b->theta);
        memcpy(b->pp, b->p, sizeof b->p);
        b->pn = b->n;
        b->n = 0;
        b->row = s->cycle;
    }
    if (b->n < 4096) {
        b->theta[b->n] = engine_local_angle(s->m, 0, s->phi);
        b->p[b->n++] = s->ws->co[0].p_mc;
    }
    return TD_OK;
}

/* tdsim's command line in-process; its error output on stderr if it fails. */
static int run_cli(int argc, char **argv)
{
    FILE *o = tmpfile(), *e = tmpfile();
    const int rc = cli_main(argc, argv, NULL, o, e);
    if (rc != 0) {
        char msg[2048] = "";
        rewind(e);
        msg[fread(msg, 1, sizeof msg - 1, e)] = '\0';
        fprintf(stderr, "tdsim %s failed (%d): %s\n", argv[1], rc, msg);
    }
    fclose(o);
    fclose(e);
    return rc;
}

/* The comparison whose page is tested: a motored DI trace (the model's, 1 deg, with a line of
 * text that needs escaping in its description) and two points. */
static int make_report(void)
{
    static sample_buf b;
    b.row = -1;
    const record_observer obs = {.ctx = &b, .sample = on_sample};
    sim_options so = {.traces = 1, .observer = &obs};
    const char *sets[] = {"cylinder.chamber=di", "run.trace_step_deg=1"};
    sim_result r;
    td_error err;
    if (tdcase_run("cases/single_cylinder_motored.ini", sets, 2, MODEL_TRANSIENT, &so, &r, &err))
        return -1;
    sim_result_free(&r);
    if (b.n != 720) {
        memcpy(b.theta, b.ptheta, sizeof b.theta);
        memcpy(b.p, b.pp, sizeof b.p);
        b.n = b.pn;
    }
    char p[700];
    snprintf(p, sizeof p, "%s/motored.txt", dir);
    FILE *f = fopen(p, "w");
    if (!f)
        return -1;
    for (int i = 0; i < b.n; i++) {
        double a = b.theta[i] / TD_DEG;
        if (a >= 360 - 1e-6) /* the window's start, -360 deg (360 less a rounding) */
            a -= 720;
        fprintf(f, "%.3f %.6f %.6f\n", a, b.p[i] / TD_BAR, b.p[i] / TD_BAR * 1.002);
    }
    fclose(f);
    snprintf(p, sizeof p, "%s/points.txt", dir);
    f = fopen(p, "w");
    fprintf(f, "point,speed_rpm,pmax_bar,T_exh_K\nA,1500,91.5,560\nB,1350,90.25,551\n");
    fclose(f);
    snprintf(p, sizeof p, "%s/page.ini", dir);
    f = fopen(p, "w");
    fprintf(f, "include = %s/cases/single_cylinder_motored.ini\n[case]\nname = page\n"
               "description = a <b>test</b> & \"page\"\n[cylinder]\nchamber = di\n"
               "[measurement.motored]\nfile = motored.txt\nkind = trace\nsigma.p_bar = 0.05\n"
               "[measurement.points]\nfile = points.txt\nkind = points\nsigma.pmax_bar = 0.8\n",
            root);
    fclose(f);
    snprintf(out_dir, sizeof out_dir, "%s/out", dir);
    char a0[] = "tdsim", a1[] = "compare", a3[] = "--out", a5[] = "--quiet";
    char *argv[] = {a0, a1, p, a3, out_dir, a5, NULL};
    if (run_cli(6, argv) != 0)
        return -1;
    /* the diagnosis of the same case, its page with an overlay per measurement */
    snprintf(diag_dir, sizeof diag_dir, "%s/diag", dir);
    char d1[] = "diagnose", d2[] = "--candidates", d3[] = "effects", d4[] = "--effects",
         d5[] = "crevice", d6[] = "--top", d7[] = "1";
    char *dargv[] = {a0, d1, p, d2, d3, d4, d5, d6, d7, a3, diag_dir, a5, NULL};
    return run_cli(12, dargv) == 0 ? 0 : -1;
}

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof dir, "/tmp/tdsim_test_html_XXXXXX");
    if (!getcwd(root, sizeof root) || !mkdtemp(dir))
        return -1;
    return make_report();
}

static int teardown(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    return system(cmd) == 0 ? 0 : -1;
}

/* The whole of a file (malloc'ed), or NULL. */
static char *read_all(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    const long n = ftell(f);
    rewind(f);
    char *s = malloc((size_t)n + 1);
    if (s) {
        s[fread(s, 1, (size_t)n, f)] = '\0';
    }
    fclose(f);
    return s;
}

static int count(const char *hay, const char *needle)
{
    int n = 0;
    for (const char *p = hay; (p = strstr(p, needle)); p += strlen(needle))
        n++;
    return n;
}

/* Without a browser: self-contained, escaped, one image per measurement. */
static void test_page_is_self_contained(void **state)
{
    (void)state;
    char p[700];
    snprintf(p, sizeof p, "%s/report.html", out_dir);
    char *s = read_all(p);
    assert_non_null(s);
    assert_non_null(strstr(s, "a &lt;b&gt;test&lt;/b&gt; &amp; &quot;page&quot;"));
    assert_null(strstr(s, "<b>test</b>"));
    assert_null(strstr(s, "src=\"http"));
    assert_null(strstr(s, "href=\"http"));
    assert_null(strstr(s, "<link"));
    assert_int_equal(count(s, "<img "), 2);
    assert_int_equal(count(s, "src=\"data:image/png;base64,"), 2);
    assert_non_null(strstr(s, "<h2>Where it fails</h2>"));
    free(s);
    /* base64 as RFC 4648 (its test vectors) */
    char b[16];
    html_base64((const unsigned char *)"foob", 4, b);
    assert_string_equal(b, "Zm9vYg==");
    html_base64((const unsigned char *)"fooba", 5, b);
    assert_string_equal(b, "Zm9vYmE=");
    html_base64((const unsigned char *)"foobar", 6, b);
    assert_string_equal(b, "Zm9vYmFy");
}

/* Run the browser with args; its standard output into out_path (or /dev/null). Returns its
 * exit status, or -1 if it did not end within the guard. */
static int browser(const char *exe, char *const *args, const char *out_path)
{
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        int fd = open(out_path ? out_path : "/dev/null", O_WRONLY | O_CREAT | O_TRUNC, 0644);
        int nul = open("/dev/null", O_WRONLY);
        if (fd >= 0)
            dup2(fd, 1);
        if (nul >= 0)
            dup2(nul, 2);
        execv(exe, args);
        _exit(127);
    }
    const time_t end = time(NULL) + BROWSER_LIMIT_S;
    int status = 0;
    for (;;) {
        pid_t w = waitpid(pid, &status, WNOHANG);
        if (w == pid)
            break;
        if (time(NULL) > end) {
            kill(pid, SIGKILL);
            waitpid(pid, &status, 0);
            return -1;
        }
        struct timespec ts = {0, 50000000};
        nanosleep(&ts, NULL);
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/* The page dir/report.html in chromium: every one of its nimages images decoded, and the
 * screenshot not blank: the figures' model-red in it and, with blue, their measured-blue (a
 * diagnosis's overlays draw the model before in grey, the first candidate in red). */
static void page_in_browser(const char *page_dir, int nimages, const char *tag, int blue_too)
{
    char exe[1024], gp[1024];
    if (!find_program("chromium", exe, sizeof exe) &&
        !find_program("chromium-browser", exe, sizeof exe)) {
        print_message("SKIPPED: no chromium on PATH: the page is not tested in a browser here "
                      "(CI installs Debian's chromium: sh scripts/install_deps.sh)\n");
        skip();
    }
    if (!find_program("gnuplot", gp, sizeof gp)) {
        print_message("SKIPPED: no gnuplot on PATH: the page has no figures to load "
                      "(sh scripts/install_deps.sh installs gnuplot-nox)\n");
        skip();
    }
    char url[800], shot[700], dom[700], prof1[700], prof2[700], ss[800], pd1[800], pd2[800];
    snprintf(url, sizeof url, "file://%s/report.html", page_dir); /* absolute */
    snprintf(shot, sizeof shot, "%s/shot_%s.png", dir, tag);
    snprintf(dom, sizeof dom, "%s/dom_%s.html", dir, tag);
    snprintf(prof1, sizeof prof1, "%s/profile1_%s", dir, tag);
    snprintf(prof2, sizeof prof2, "%s/profile2_%s", dir, tag);
    mkdir(prof1, 0700);
    mkdir(prof2, 0700);
    snprintf(ss, sizeof ss, "--screenshot=%s", shot);
    snprintf(pd1, sizeof pd1, "--user-data-dir=%s", prof1);
    snprintf(pd2, sizeof pd2, "--user-data-dir=%s", prof2);
    char f0[] = "--headless", f1[] = "--no-sandbox", f2[] = "--disable-gpu",
         f3[] = "--disable-quic", f4[] = "--no-first-run", f5[] = "--disable-background-networking",
         f6[] = "--disable-component-update", f7[] = "--disable-sync",
         ws[] = "--window-size=1400,2400", hs[] = "--hide-scrollbars", dd[] = "--dump-dom";
    char *a1[] = {exe, f0, f1, f2, f3, f4, f5, f6, f7, pd1, ws, hs, ss, url, NULL};
    assert_int_equal(browser(exe, a1, NULL), 0);
    char *a2[] = {exe, f0, f1, f2, f3, f4, f5, f6, f7, pd2, dd, url, NULL};
    assert_int_equal(browser(exe, a2, dom), 0);
    /* every image decoded: the page's script appends [images N/M] to the title after load */
    char *d = read_all(dom);
    assert_non_null(d);
    char want[64];
    snprintf(want, sizeof want, "[images %d/%d]", nimages, nimages);
    if (!strstr(d, want))
        fail_msg("the dumped DOM's title does not say %s: %.300s", want,
                 strstr(d, "<title>") ? strstr(d, "<title>") : d);
    free(d);
    /* the screenshot is not blank: decode it and look at its pixels */
    png_image img;
    memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    assert_true(png_image_begin_read_from_file(&img, shot));
    img.format = PNG_FORMAT_RGB;
    unsigned char *px = malloc(PNG_IMAGE_SIZE(img));
    assert_non_null(px);
    assert_true(png_image_finish_read(&img, NULL, px, 0, NULL));
    assert_int_equal(img.width, 1400);
    const size_t n = (size_t)img.width * img.height;
    size_t ink = 0, blue = 0, red = 0;
    for (size_t i = 0; i < n; i++) {
        const int r = px[3 * i], g = px[3 * i + 1], b = px[3 * i + 2];
        ink += r + g + b < 3 * 235;
        blue += abs(r - 0x1f) < 40 && abs(g - 0x77) < 40 && abs(b - 0xb4) < 40; /* measured */
        red += abs(r - 0xd6) < 40 && abs(g - 0x27) < 40 && abs(b - 0x28) < 40;  /* model */
    }
    free(px);
    print_message("%s: screenshot %ux%u: %.1f %% ink, %zu measured-blue and %zu model-red pixels\n", tag,
                  img.width, img.height, 100.0 * ink / n, blue, red);
    /* text, tables and two figures cover far more than 2 % of a page; the figures' two line
     * colours must both be there (an image that did not render has none) */
    assert_true(ink > n / 50);
    assert_true(!blue_too || blue > 200);
    assert_true(red > 200);
}

static void test_page_in_browser(void **state)
{
    (void)state;
    page_in_browser(out_dir, 2, "compare", 1);
}

/* tdsim diagnose's page: self-contained and escaped like the comparison's, an overlay per
 * measurement (the motored trace and the points), in the browser too. */
static void test_diagnosis_page(void **state)
{
    (void)state;
    char p[700];
    snprintf(p, sizeof p, "%s/report.html", diag_dir);
    char *s = read_all(p);
    assert_non_null(s);
    assert_null(strstr(s, "src=\"http"));
    assert_null(strstr(s, "<link"));
    assert_int_equal(count(s, "src=\"data:image/png;base64,"), 2);
    assert_non_null(strstr(s, "-&gt;")); /* the verdict's "chi2/dof a -> b", escaped */
    assert_null(strstr(s, " -> "));
    free(s);
    page_in_browser(diag_dir, 2, "diagnose", 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_page_is_self_contained),
        cmocka_unit_test(test_page_in_browser),
        cmocka_unit_test(test_diagnosis_page),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
