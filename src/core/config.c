/*
 * Configuration: INI text -> validated hf_config.
 *
 * One const table lists every key: section, name, type, field, default, unit, allowed range
 * and a one-line description. Parsing, range checks, error messages, the nearest-key hint and
 * `hopperflow config` all read this table, so a new key is one line here plus its field in
 * include/hopperflow.h. The INI syntax is parsed by inih (Debian libinih); line numbers come
 * from our own line reader, since Debian's inih is built without INI_HANDLER_LINENO.
 */
#include "hopperflow.h"
#include "config_table.h"

#include <ini.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define F(field) offsetof(hf_config, field)
#define INF HUGE_VAL

/* Ranges: lo/hi with inclusive flags. POS = (0, inf), NONNEG = [0, inf). */
#define POS 0.0, INF, 0, 0
#define NONNEG 0.0, INF, 1, 0
#define ANY -INF, INF, 0, 0
#define OPEN01 0.0, 1.0, 0, 0

const hf_cfg_key hf_cfg_keys[] = {
    {"hopper", "outlet_diameter", HF_CFG_REAL, F(hopper.outlet_diameter), "1.0", "m", POS,
     HF_CFG_LENGTH, "outlet (orifice) diameter D0"},
    {"hopper", "diameter", HF_CFG_REAL, F(hopper.diameter), "3.0", "m", POS, HF_CFG_LENGTH,
     "hopper (cylinder) diameter D"},
    {"hopper", "fill_height", HF_CFG_REAL, F(hopper.fill_height), "6.0", "m", POS, HF_CFG_LENGTH,
     "fill height H of the packed bed"},
    {"hopper", "beverloo_k", HF_CFG_REAL, F(hopper.beverloo_k), "1.5", "", NONNEG, 0,
     "k in the Beverloo diameter D_B = D0 - k d"},
    {"particles", "diameter", HF_CFG_REAL, F(particles.diameter), "0.0625", "m", POS,
     HF_CFG_LENGTH, "particle diameter d"},
    {"particles", "density", HF_CFG_REAL, F(particles.density), "2700", "kg/m^3", POS, 0,
     "particle (solid) density rho_p"},
    {"particles", "friction", HF_CFG_REAL, F(particles.friction), "0.3", "", NONNEG, 0,
     "particle-particle Coulomb friction coefficient mu"},
    {"gas", "viscosity", HF_CFG_REAL, F(gas.viscosity), "1.8e-5", "Pa s", POS, 0,
     "dynamic viscosity eta"},
    {"gas", "density", HF_CFG_REAL, F(gas.density), "1.2", "kg/m^3", POS, 0, "gas density rho_g"},
    {"run", "scale", HF_CFG_REAL, F(run.scale), "1.0", "", POS, 0,
     "scale factor s multiplying every length (Table I)"},
    {"run", "gravity", HF_CFG_REAL, F(run.gravity), "9.8", "m/s^2", POS, 0,
     "magnitude of gravity g"},
    {"theory", "voidage", HF_CFG_REAL, F(theory.voidage), "0.44", "", OPEN01, 0,
     "eps_b, gas volume fraction in the free-fall region"},
    {"theory", "alpha", HF_CFG_REAL, F(theory.alpha), "-1", "", ANY, 0,
     "ratio of gas to solid volume flow in the gas law, Eq. (19); -1 for a closed hopper"},
    {"theory", "carman_kozeny", HF_CFG_REAL, F(theory.carman_kozeny), "180", "", POS, 0,
     "Carman-Kozeny constant K (Crewdson, Altenkirch)"},
    {"theory", "cone_angle", HF_CFG_REAL, F(theory.cone_angle), "45", "degrees", 0.0, 90.0, 0, 1,
     0, "angle beta of the stagnant zone from the vertical (Crewdson, Altenkirch)"},
    {"theory", "compressibility", HF_CFG_REAL, F(theory.compressibility), "0.025", "", NONNEG, 0,
     "Crewdson's compressibility index c"},
    {"theory", "bulk_density", HF_CFG_REAL, F(theory.bulk_density), NULL, "kg/m^3", POS,
     HF_CFG_OPTIONAL,
     "bulk density rho_b in the free-fall region; default (1 - voidage) * particles.density"},
    {"theory", "beverloo_c", HF_CFG_REAL, F(theory.beverloo_c), "0.62831853071795865", "", POS,
     0, "Beverloo constant C in Eq. (1); pi/5 from Eq. (14)"},
};
const size_t hf_cfg_n_keys = sizeof hf_cfg_keys / sizeof hf_cfg_keys[0];

_Static_assert(sizeof hf_cfg_keys / sizeof hf_cfg_keys[0] <= HF_CONFIG_MAX_KEYS,
               "raise HF_CONFIG_MAX_KEYS");

/* ------------------------------------------------------------------------------------------ */

static double *real_field(hf_config *cfg, const hf_cfg_key *k)
{
    return (double *)((char *)cfg + k->offset);
}

const hf_cfg_key *hf_cfg_find(const char *section, const char *key)
{
    for (size_t i = 0; i < hf_cfg_n_keys; i++)
        if (!strcmp(hf_cfg_keys[i].section, section) && !strcmp(hf_cfg_keys[i].key, key))
            return &hf_cfg_keys[i];
    return NULL;
}

static size_t key_index(const hf_cfg_key *k) { return (size_t)(k - hf_cfg_keys); }

void hf_cfg_range_text(const hf_cfg_key *k, char *buf, size_t n)
{
    char lo[32], hi[32];
    if (isinf(k->lo))
        snprintf(lo, sizeof lo, "-inf");
    else
        snprintf(lo, sizeof lo, "%g", k->lo);
    if (isinf(k->hi))
        snprintf(hi, sizeof hi, "inf");
    else
        snprintf(hi, sizeof hi, "%g", k->hi);
    snprintf(buf, n, "%c%s, %s%c%s%s", k->lo_incl ? '[' : '(', lo, hi, k->hi_incl ? ']' : ')',
             k->unit[0] ? " " : "", k->unit);
}

/* Levenshtein distance, for "did you mean". */
static size_t edit_distance(const char *a, const char *b)
{
    size_t na = strlen(a), nb = strlen(b);
    if (na > 63 || nb > 63)
        return 64;
    size_t row[64];
    for (size_t j = 0; j <= nb; j++)
        row[j] = j;
    for (size_t i = 1; i <= na; i++) {
        size_t diag = row[0];
        row[0] = i;
        for (size_t j = 1; j <= nb; j++) {
            size_t up = row[j];
            size_t best = diag + (a[i - 1] != b[j - 1]);
            if (row[j] + 1 < best)
                best = row[j] + 1;
            if (row[j - 1] + 1 < best)
                best = row[j - 1] + 1;
            row[j] = best;
            diag = up;
        }
    }
    return row[nb];
}

/* The nearest "section.key" to the unknown pair, or NULL when none is close. */
static void nearest_key(const char *section, const char *key, char *out, size_t n)
{
    char want[160], cand[160];
    snprintf(want, sizeof want, "%s.%s", section, key);
    size_t best = (size_t)-1;
    out[0] = '\0';
    for (size_t i = 0; i < hf_cfg_n_keys; i++) {
        snprintf(cand, sizeof cand, "%s.%s", hf_cfg_keys[i].section, hf_cfg_keys[i].key);
        size_t dist = edit_distance(want, cand);
        /* a key that exists under another section is a near miss too */
        if (!strcmp(hf_cfg_keys[i].key, key) && dist > 1)
            dist = 1;
        if (dist < best) {
            best = dist;
            snprintf(out, n, "%s", cand);
        }
    }
    size_t limit = strlen(want) / 3 > 2 ? strlen(want) / 3 : 2;
    if (best > limit)
        out[0] = '\0';
}

static int section_known(const char *section)
{
    for (size_t i = 0; i < hf_cfg_n_keys; i++)
        if (!strcmp(hf_cfg_keys[i].section, section))
            return 1;
    return 0;
}

/* Parse a real number that fills the whole string (surrounding blanks allowed). */
int hf_cfg_parse_real(const char *s, double *out)
{
    char *end;
    while (*s == ' ' || *s == '\t')
        s++;
    if (!*s)
        return 0;
    double v = strtod(s, &end);
    while (*end == ' ' || *end == '\t')
        end++;
    if (*end || !isfinite(v))
        return 0;
    *out = v;
    return 1;
}

static int in_range(const hf_cfg_key *k, double v)
{
    if (k->lo_incl ? v < k->lo : v <= k->lo)
        return 0;
    if (k->hi_incl ? v > k->hi : v >= k->hi)
        return 0;
    return 1;
}

/* Set one key from its text; on failure append an error naming origin, key, value, range. */
static hf_status assign(hf_config *cfg, const char *section, const char *key, const char *value,
                        const char *origin, hf_diag *diag)
{
    const hf_cfg_key *k = hf_cfg_find(section, key);
    if (!k) {
        char hint[160];
        if (!section_known(section)) {
            nearest_key(section, key, hint, sizeof hint);
            hf_diag_error(diag, "%s: unknown section [%s] (key %s = %s)%s%s%s", origin, section,
                          key, value, hint[0] ? "; did you mean " : "", hint,
                          hint[0] ? "?" : "");
        } else {
            nearest_key(section, key, hint, sizeof hint);
            hf_diag_error(diag, "%s: unknown key '%s' in section [%s] (value %s)%s%s%s", origin,
                          key, section, value, hint[0] ? "; did you mean " : "", hint,
                          hint[0] ? "?" : "");
        }
        return HF_EINVAL;
    }
    char range[96];
    hf_cfg_range_text(k, range, sizeof range);
    double v;
    if (!hf_cfg_parse_real(value, &v)) {
        hf_diag_error(diag, "%s: %s.%s = '%s' is not a number (expected a real number in %s)",
                      origin, section, key, value, range);
        return HF_EINVAL;
    }
    if (!in_range(k, v)) {
        hf_diag_error(diag, "%s: %s.%s = %s is out of range: allowed %s (%s)", origin, section,
                      key, value, range, k->doc);
        return HF_EINVAL;
    }
    size_t i = key_index(k);
    *real_field(cfg, k) = v;
    snprintf(cfg->origins[i].where, sizeof cfg->origins[i].where, "%s", origin);
    return HF_OK;
}

void hf_config_init(hf_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    for (size_t i = 0; i < hf_cfg_n_keys; i++) {
        const hf_cfg_key *k = &hf_cfg_keys[i];
        double v = NAN;
        if (k->def && !hf_cfg_parse_real(k->def, &v))
            v = NAN; /* a table bug; the unit test of the table catches it */
        *real_field(cfg, k) = v;
    }
}

int hf_config_is_set(const hf_config *cfg, const char *section, const char *key)
{
    const hf_cfg_key *k = hf_cfg_find(section, key);
    return k && cfg->origins[key_index(k)].where[0] != '\0';
}

double hf_config_length(const hf_config *cfg, double value) { return value * cfg->run.scale; }

/* ------------------------------------------------------------------------------------------ */
/* Files                                                                                      */

typedef struct reader_state {
    FILE *f;
    int line;      /* number of the line last read */
    int long_line; /* first line longer than the parser's limit, 0 if none */
} reader_state;

static char *read_line(char *buf, int n, void *stream)
{
    reader_state *st = stream;
    char *r = fgets(buf, n, st->f);
    if (!r)
        return NULL;
    st->line++;
    size_t len = strlen(buf);
    if (len == (size_t)n - 1 && buf[len - 1] != '\n') {
        int c;
        while ((c = fgetc(st->f)) != EOF && c != '\n')
            ;
        if (!st->long_line)
            st->long_line = st->line;
    }
    return r;
}

typedef struct load_state {
    hf_config *cfg;
    hf_diag *diag;
    reader_state *reader;
    const char *path;
    int failed;
} load_state;

static int on_key(void *user, const char *section, const char *name, const char *value)
{
    load_state *ls = user;
    char origin[256], val[256];
    snprintf(origin, sizeof origin, "%s:%d", ls->path, ls->reader->line);
    /* allow "key = value   # comment" as well as inih's ';' comments */
    snprintf(val, sizeof val, "%s", value);
    for (char *p = val; *p; p++)
        if (*p == '#' && (p == val || p[-1] == ' ' || p[-1] == '\t')) {
            *p = '\0';
            break;
        }
    for (size_t n = strlen(val); n && (val[n - 1] == ' ' || val[n - 1] == '\t'); n--)
        val[n - 1] = '\0';

    const hf_cfg_key *k = hf_cfg_find(section, name);
    if (k) {
        const char *prev = ls->cfg->origins[key_index(k)].where;
        size_t plen = strlen(ls->path);
        if (!strncmp(prev, ls->path, plen) && prev[plen] == ':')
            hf_diag_warning(ls->diag, "%s: %s.%s given again (first at %s); the later value wins",
                            origin, section, name, prev);
    }
    if (assign(ls->cfg, section, name, val, origin, ls->diag) != HF_OK)
        ls->failed = 1;
    return 1; /* keep going: report every error of the file at once */
}

hf_status hf_config_load_file(hf_config *cfg, const char *path, hf_diag *diag)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        hf_diag_error(diag, "%s: cannot open the configuration file", path);
        return HF_EIO;
    }
    reader_state rs = {f, 0, 0};
    load_state ls = {cfg, diag, &rs, path, 0};
    int rc = ini_parse_stream(read_line, &rs, on_key, &ls);
    fclose(f);
    if (rs.long_line) {
        hf_diag_error(diag, "%s:%d: line longer than %d characters", path, rs.long_line,
                      INI_MAX_LINE - 1);
        ls.failed = 1;
    } else if (rc > 0) {
        hf_diag_error(diag,
                      "%s:%d: malformed line (expected '[section]', 'key = value' or a comment)",
                      path, rc);
        ls.failed = 1;
    } else if (rc < 0) {
        hf_diag_error(diag, "%s: cannot read the configuration file", path);
        return HF_EIO;
    }
    snprintf(cfg->file, sizeof cfg->file, "%s", path);
    return ls.failed ? HF_EINVAL : HF_OK;
}

hf_status hf_config_set(hf_config *cfg, const char *assignment, const char *origin, hf_diag *diag)
{
    char buf[512];
    snprintf(buf, sizeof buf, "%s", assignment);
    char *eq = strchr(buf, '=');
    char *dot = strchr(buf, '.');
    if (!eq || !dot || dot > eq || dot == buf || eq == dot + 1) {
        hf_diag_error(diag, "%s %s: expected section.key=value", origin, assignment);
        return HF_EINVAL;
    }
    *eq = '\0';
    *dot = '\0';
    char where[600];
    snprintf(where, sizeof where, "%s %s", origin, assignment);
    /* trim blanks around the key and the value */
    char *key = dot + 1, *value = eq + 1;
    while (*value == ' ')
        value++;
    for (size_t n = strlen(key); n && key[n - 1] == ' '; n--)
        key[n - 1] = '\0';
    return assign(cfg, buf, key, value, where, diag);
}

/* ------------------------------------------------------------------------------------------ */
/* Cross-key validation                                                                       */

static const char *origin_of(const hf_config *cfg, const char *section, const char *key)
{
    const hf_cfg_key *k = hf_cfg_find(section, key);
    const char *w = k ? cfg->origins[key_index(k)].where : "";
    return w[0] ? w : "default";
}

hf_status hf_config_validate(hf_config *cfg, hf_diag *diag)
{
    int bad = 0;
    const double D0 = cfg->hopper.outlet_diameter, D = cfg->hopper.diameter;
    const double H = cfg->hopper.fill_height, d = cfg->particles.diameter;
    const double kb = cfg->hopper.beverloo_k, s = cfg->run.scale;

    if (D0 <= kb * d) {
        hf_diag_error(diag,
                      "hopper.outlet_diameter = %g m (%s) must exceed hopper.beverloo_k * "
                      "particles.diameter = %g * %g = %g m (%s): the Beverloo diameter "
                      "D_B = D0 - k d must be positive",
                      D0, origin_of(cfg, "hopper", "outlet_diameter"), kb, d, kb * d,
                      origin_of(cfg, "particles", "diameter"));
        bad = 1;
    }
    if (D <= D0) {
        hf_diag_error(diag,
                      "hopper.diameter = %g m (%s) must exceed hopper.outlet_diameter = %g m (%s)",
                      D, origin_of(cfg, "hopper", "diameter"), D0,
                      origin_of(cfg, "hopper", "outlet_diameter"));
        bad = 1;
    }
    /* the gas law needs a positive viscous time scale, Eq. (19) */
    const double eps = cfg->theory.voidage, alpha = cfg->theory.alpha;
    const double factor = 1.0 - alpha * (1.0 - eps) / eps;
    if (factor <= 0.0) {
        hf_diag_error(diag,
                      "theory.alpha = %g (%s) with theory.voidage = %g gives 1 - alpha (1 - eps)/eps "
                      "= %g <= 0, so tau_eta of Eq. (19) is not positive; allowed alpha < eps/(1 - "
                      "eps) = %g",
                      alpha, origin_of(cfg, "theory", "alpha"), eps, factor, eps / (1.0 - eps));
        bad = 1;
    }
    /* bulk density and voidage: derive the one not given from the other */
    const int rho_set = hf_config_is_set(cfg, "theory", "bulk_density");
    const int eps_set = hf_config_is_set(cfg, "theory", "voidage");
    const double rho_p = cfg->particles.density;
    if (!rho_set) {
        cfg->theory.bulk_density = (1.0 - eps) * rho_p;
    } else if (cfg->theory.bulk_density >= rho_p) {
        hf_diag_error(diag,
                      "theory.bulk_density = %g kg/m^3 (%s) must be below particles.density = %g "
                      "kg/m^3 (a solid fraction below 1)",
                      cfg->theory.bulk_density, origin_of(cfg, "theory", "bulk_density"), rho_p);
        bad = 1;
    } else if (!eps_set) {
        cfg->theory.voidage = 1.0 - cfg->theory.bulk_density / rho_p;
    } else {
        double implied = (1.0 - eps) * rho_p;
        if (fabs(cfg->theory.bulk_density - implied) > 1e-6 * implied)
            hf_diag_warning(diag,
                            "theory.bulk_density = %g kg/m^3 and theory.voidage = %g (solid "
                            "fraction times particle density gives %g kg/m^3) disagree; rho_b is "
                            "used as the prefactor and eps_b in the drag time scale",
                            cfg->theory.bulk_density, eps, implied);
    }
    if (bad)
        return HF_EINVAL;

    /* outside the range where the discharge laws hold: warn, do not refuse */
    if (D0 < 6.0 * d)
        hf_diag_warning(diag,
                        "hopper.outlet_diameter = %g m is below 6 particle diameters (%g m): flow "
                        "is intermittent and may jam; Eq. (1) holds for D0 > 6 d",
                        D0 * s, 6.0 * d * s);
    if (D < 2.5 * D0)
        hf_diag_warning(diag,
                        "hopper.diameter = %g m is below 2.5 outlet diameters (%g m): the walls "
                        "may change the flow rate",
                        D * s, 2.5 * D0 * s);
    if (H < D)
        hf_diag_warning(diag,
                        "hopper.fill_height = %g m is below the hopper diameter %g m: the base "
                        "pressure has not saturated (Janssen) and the rate may not be constant",
                        H * s, D * s);
    return HF_OK;
}

/* ------------------------------------------------------------------------------------------ */

/* Shortest decimal that reads back to the same double. */
void hf_cfg_format_real(double v, char *buf, size_t n)
{
    for (int prec = 6; prec <= 17; prec++) {
        snprintf(buf, n, "%.*g", prec, v);
        if (strtod(buf, NULL) == v)
            return;
    }
}

void hf_config_print(const hf_config *cfg, void *stdio_file)
{
    FILE *out = stdio_file;
    const char *section = "";
    fprintf(out, "; hopperflow %s effective configuration%s%s\n", HF_VERSION,
            cfg->file[0] ? " from " : " (defaults)", cfg->file);
    if (cfg->run.scale != 1.0)
        fprintf(out, "; lengths are as given; run.scale = %g multiplies them\n", cfg->run.scale);
    for (size_t i = 0; i < hf_cfg_n_keys; i++) {
        const hf_cfg_key *k = &hf_cfg_keys[i];
        if (strcmp(section, k->section)) {
            section = k->section;
            fprintf(out, "%s[%s]\n", i ? "\n" : "", section);
        }
        char val[40], line[96];
        hf_cfg_format_real(*(const double *)((const char *)cfg + k->offset), val, sizeof val);
        snprintf(line, sizeof line, "%s = %s", k->key, val);
        const char *where = cfg->origins[i].where;
        fprintf(out, "%-34s ; %s%s%s", line, k->unit[0] ? k->unit : "-", ", ", k->doc);
        if (where[0])
            fprintf(out, " [%s]", where);
        else if (!k->def)
            fprintf(out, " [derived]");
        if ((k->flags & HF_CFG_LENGTH) && cfg->run.scale != 1.0) {
            char eff[40];
            hf_cfg_format_real(hf_config_length(cfg, *(const double *)((const char *)cfg +
                                                                        k->offset)),
                               eff, sizeof eff);
            fprintf(out, " (effective %s m)", eff);
        }
        fputc('\n', out);
    }
}
