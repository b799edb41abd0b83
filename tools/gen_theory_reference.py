#!/usr/bin/python3
"""Generate tests/data/theory_reference.csv, the high-precision reference
values that the hopperflow C tests compare against (to 1e-10 relative).

Run from anywhere with the system interpreter (needs mpmath, tested with
python3-mpmath 1.2.1):

    /usr/bin/python3 tools/gen_theory_reference.py [output.csv]

The default output is tests/data/theory_reference.csv next to this tools/
directory.  Everything is computed with mpmath at WORK_DPS decimal digits,
every quantity is obtained by two independent methods, and the script aborts
(non-zero exit status) if they disagree by more than VERIFY_RTOL relative.

Physics ("Granular flow during hopper discharge")
--------------------------------------------------
Nondimensional outlet velocity.  For a >= 0,

    v(a) = 1 + W0(-exp(-1 - a)),

W0 being the principal branch of the Lambert W function; equivalently v is
the root in [0, 1) of

    -v - ln(1 - v) = a.

Near a = 0 the argument of W0 approaches the branch point -1/e and
v ~ sqrt(2a) - 2a/3; for large a, 1 - v ~ exp(-1 - a).

Flow-rate bracket of Eq. (25).  For k > 0,

    I(k) = 1 + 2 Int_0^1 rbar W0(-exp(-k sqrt(1 - rbar^2) - 1)) drbar
         = 2 Int_0^1 h v(k h) dh                      (h = sqrt(1 - rbar^2)).

Closed form (Eq. 26, with its sign corrected):

    I(k) = 1 - (1/k^2) [5/6 + (w^2/6)(2w + 3) + w(w + 2)(k + 1)],
    w    = W0(-exp(-k - 1)).

I(k) ~ (4 sqrt(2)/5) sqrt(k) - (4/9) k for k -> 0, I(k) -> 1 for k -> oo.
Both expressions cancel catastrophically for small k (at k = 1e-14 the
closed form loses ~30 digits, the bracket is O(1) while I(k) k^2 ~ 1e-35),
which is why WORK_DPS is large.

Table I.  For each scale factor s (all base lengths multiplied by s):

    D0 = 1.0 s (outlet diameter),  d = 0.0625 s (particle diameter),
    D_B = D0 - 1.5 d (Beverloo k = 1.5),  R_B = D_B / 2,
    rho_p = 2700, eta = 1.8e-5, g = 9.8, eps = 0.44, rho_b = (1 - eps) rho_p,
    alpha = -1 (gas law), K = 180 (Carman-Kozeny), beta = 45 deg, c = 0.025.

    tau_i   = sqrt(R_B / g)
    tau_eta = (1 - alpha (1 - eps)/eps)^(-1) rho_p d^2 / (18 eta)
    k       = (tau_i / tau_eta)^2,    St = 1 / sqrt(k)

    Q_beverloo = (pi/5) rho_b sqrt(g) D_B^(5/2)
    Q_terminal = pi rho_b R_B^2 tau_eta g
    Q_gas      = Q_terminal I(k)

    Crewdson: Q = C0 sqrt(D_B^5) sqrt(rho_b^2 g - a Q), C0 = pi/5,
        a = 2 K eta (1 - eps) / (pi eps^2 d^2 D0^2 (1 - cos beta)
                                 [eps (1 - eps) + c (3 - eps)]),
      i.e. the positive root of Q^2 + C0^2 D_B^5 a Q - C0^2 D_B^5 rho_b^2 g = 0.

    Altenkirch, for alpha_A in {-1, 0, +1}:
        gamma = sqrt(D0) / (4 rho_b sqrt(g)) (K eta / d^2) ((1 - eps)/eps)^2
                (1 - alpha_A (1 - eps)/eps)
        C = (pi/6) [(gamma^2 + 1)^(3/2) - (gamma^2 + cos beta)^(3/2)
                    + (3/2) gamma (cos beta - 1)] / sin(beta)^(5/2)
        Q = C rho_b sqrt(g) D_B^(5/2)
      (the bracket cancels like gamma^-4 for large gamma).

All Table I quantities are in SI units (Q in kg/s).

Output format
-------------
One '#' comment line (generator, mpmath version, precision), the header line
"kind,x,value", then one row per reference value.  x is printed with 17
significant digits and value with 25 significant digits, both in C-style
exponent notation ("%.16e" / "%.24e").  Every value is computed at exactly
the decimal number printed in the x column, so the C side may parse x from
the file.

    kind = v             x = a            value = v(a)
    kind = I             x = k            value = I(k); k = 10^(j/4) rounded
                                          to 17 significant digits,
                                          j = -56 .. 16 (1e-14 .. 1e4)
    kind = <table1 name> x = s (Table I scale factor), value = the quantity;
                         names: Q_beverloo, Q_gas, Q_terminal, Q_crewdson,
                         Q_altenkirch_m1, Q_altenkirch_0, Q_altenkirch_p1
                         (alpha_A = -1, 0, +1), stokes_number (St), k.

Independent checks performed (abort on failure)
-----------------------------------------------
  * v(a): Lambert W formula vs. Newton iteration on the implicit equation,
    written in L = ln(1 - v) as expm1(L) - L = a (no Lambert W involved).
  * I(k): tanh-sinh quadrature of 4 t^3 v(k t^2) over t in [0, 1]
    (h = t^2 removes the sqrt(h) behaviour of v at h = 0; the interval is
    split geometrically at h = 4^m / k to resolve the boundary layer of
    width ~1/k) vs. the closed form.
  * Crewdson: the root is substituted back into the original equation.
  * Altenkirch: the bracket equals (3/2) Int_{cos beta}^1
    (sqrt(gamma^2 + x) - gamma) dx, evaluated by quadrature in a
    cancellation-free form.
  * I(1e-14) / ((4 sqrt(2)/5) sqrt(1e-14)) = 1 + O(sqrt(k)); the O(sqrt(k))
    term is also compared with its known coefficient -5/(9 sqrt(2)).
  * Q_gas <= min(Q_beverloo, Q_terminal) for every Table I row.
"""

import os
import sys
import time

import mpmath
from mpmath import mp, mpf

WORK_DPS = 80          # working precision (decimal digits)
VERIFY_RTOL = mpf(10) ** -25  # max relative disagreement between methods
X_DIGITS = 17          # significant digits printed for x
VALUE_DIGITS = 25      # significant digits printed for value

V_ARGS = ["1e-16", "1e-12", "1e-8", "1e-6", "1e-4", "1e-3", "0.01", "0.05",
          "0.1", "0.2", "0.3", "0.5", "0.7", "1", "1.5", "2", "3", "5", "10",
          "20", "40", "100", "1e3", "1e4"]
I_EXPONENTS = range(-56, 17)  # k = 10^(j/4)
TABLE1_SCALES = ["1", "0.1", "0.01", "0.005", "0.0025", "0.001", "0.00075",
                 "0.0005", "0.00025", "0.0001"]


class VerificationError(RuntimeError):
    """Two independent evaluations of a reference value disagree."""


def fmt_e(x, digits):
    """Format x like C's "%.{digits-1}e" (correctly rounded, 2+ exponent
    digits)."""
    x = mpf(x)
    if x == 0:
        return "%.*e" % (digits - 1, 0.0)
    sign = "-" if x < 0 else ""
    x = abs(x)
    e = int(mpmath.floor(mpmath.log10(x)))
    lo, hi = 10 ** (digits - 1), 10 ** digits
    m = int(mpmath.nint(x * mpf(10) ** (digits - 1 - e)))
    while m < lo:          # log10 rounded up across a power of ten
        e -= 1
        m = int(mpmath.nint(x * mpf(10) ** (digits - 1 - e)))
    if m >= hi:            # log10 rounded down, or rounding carried over
        e += 1
        m = int(mpmath.nint(x * mpf(10) ** (digits - 1 - e)))
    s = str(m)
    return "%s%s.%se%s%02d" % (sign, s[0], s[1:], "-" if e < 0 else "+",
                               abs(e))


def round_sig(x, digits=X_DIGITS):
    """x rounded to `digits` significant decimal digits (exactly the number
    that fmt_e prints)."""
    return mpf(fmt_e(x, digits))


def rel_diff(a, b):
    return abs(a - b) / max(abs(a), abs(b))


def check_agree(what, a, b, rtol=VERIFY_RTOL):
    d = rel_diff(a, b)
    if not d <= rtol:
        raise VerificationError("%s: methods disagree, rel. diff %s > %s "
                                "(%s vs %s)" % (what, mpmath.nstr(d, 3),
                                                mpmath.nstr(rtol, 3),
                                                mpmath.nstr(a, 30),
                                                mpmath.nstr(b, 30)))
    return d


# ---------------------------------------------------------------------------
# v(a)
# ---------------------------------------------------------------------------

def v_lambert(a):
    """v(a) = 1 + W0(-exp(-1 - a)).

    Forming -exp(-1-a) loses about log10(1/a) digits to the branch point
    (1 + e z ~ a), so the working precision is raised accordingly."""
    a = mpf(a)
    if a == 0:
        return mpf(0)
    extra = max(0, int(-mpmath.log10(a))) + 10
    with mp.extradps(extra):
        v = 1 + mpmath.lambertw(-mpmath.exp(-1 - a)).real
    return +v


def v_newton(a):
    """v(a) from the implicit equation, without Lambert W.

    With L = ln(1 - v) the equation -v - ln(1-v) = a reads
    f(L) = expm1(L) - L - a = 0.  f is convex and decreasing for L < 0 and
    the start L0 = -(sqrt(2a) + a) has f(L0) > 0, so Newton converges
    monotonically.  v = -expm1(L)."""
    a = mpf(a)
    with mp.extradps(max(0, int(-mpmath.log10(a))) + 20):
        L = -(mpmath.sqrt(2 * a) + a)
        tol = mpf(10) ** (-mp.dps + 5)
        for _ in range(200):
            step = (mpmath.expm1(L) - L - a) / mpmath.expm1(L)
            L -= step
            if abs(step) <= tol * abs(L):
                break
        else:
            raise VerificationError("Newton for v(%s) did not converge" % a)
        v = -mpmath.expm1(L)
    return +v


# ---------------------------------------------------------------------------
# I(k)
# ---------------------------------------------------------------------------

def I_closed(k):
    """Closed form, Eq. (26) with corrected sign."""
    k = mpf(k)
    w = mpmath.lambertw(-mpmath.exp(-k - 1)).real
    bracket = mpf(5) / 6 + w ** 2 / 6 * (2 * w + 3) + w * (w + 2) * (k + 1)
    return 1 - bracket / k ** 2


def I_quad(k):
    """I(k) = 2 Int_0^1 h v(k h) dh = 4 Int_0^1 t^3 v(k t^2) dt.

    v(k t^2) is analytic in t, with complex singularities at
    |t| = sqrt(2 pi / k); splitting at t = sqrt(4^m / k) keeps every
    subinterval at most a few singularity distances long."""
    k = mpf(k)
    pts = [mpf(0)]
    m = 0
    while mpf(4) ** m / k < mpf(1) / 4:
        pts.append(mpmath.sqrt(mpf(4) ** m / k))
        m += 1
    pts.append(mpf(1))
    val, err = mp.quad(lambda t: 4 * t ** 3 * v_lambert(k * t * t), pts,
                       error=True)
    if not err <= abs(val) * VERIFY_RTOL:
        raise VerificationError("quadrature error estimate %s too large for "
                                "I(%s)" % (mpmath.nstr(err, 3), k))
    return val


def I_checked(k):
    a = I_closed(k)
    b = I_quad(k)
    d = check_agree("I(%s)" % mpmath.nstr(k, 17), a, b)
    return a, d


# ---------------------------------------------------------------------------
# Table I
# ---------------------------------------------------------------------------

def table1_row(s):
    """All Table I quantities for scale factor s; returns (dict, max
    relative disagreement found in its checks)."""
    s = mpf(s)
    pi = mp.pi
    D0 = 1 * s
    d = mpf("0.0625") * s
    D_B = D0 - mpf("1.5") * d
    R_B = D_B / 2
    rho_p = mpf(2700)
    eta = mpf("1.8e-5")
    g = mpf("9.8")
    eps = mpf("0.44")
    rho_b = (1 - eps) * rho_p
    alpha = mpf(-1)
    K = mpf(180)
    beta = mpmath.radians(45)
    c = mpf("0.025")
    cb, sb = mpmath.cos(beta), mpmath.sin(beta)

    tau_i = mpmath.sqrt(R_B / g)
    tau_eta = rho_p * d ** 2 / (18 * eta) / (1 - alpha * (1 - eps) / eps)
    k = (tau_i / tau_eta) ** 2
    St = 1 / mpmath.sqrt(k)

    Ik, dmax = I_checked(k)
    Q_beverloo = pi / 5 * rho_b * mpmath.sqrt(g) * D_B ** mpf(2.5)
    Q_terminal = pi * rho_b * R_B ** 2 * tau_eta * g
    Q_gas = Q_terminal * Ik

    # Crewdson: stable form of the positive root of Q^2 + B Q - C = 0.
    C0 = pi / 5
    a_cr = (2 * K * eta * (1 - eps)
            / (pi * eps ** 2 * d ** 2 * D0 ** 2 * (1 - cb)
               * (eps * (1 - eps) + c * (3 - eps))))
    B = C0 ** 2 * D_B ** 5 * a_cr
    Cq = C0 ** 2 * D_B ** 5 * rho_b ** 2 * g
    Q_crewdson = 2 * Cq / (B + mpmath.sqrt(B ** 2 + 4 * Cq))
    rhs = C0 * mpmath.sqrt(D_B ** 5) * mpmath.sqrt(rho_b ** 2 * g
                                                   - a_cr * Q_crewdson)
    dmax = max(dmax, check_agree("Crewdson(s=%s)" % s, Q_crewdson, rhs))

    row = {"Q_beverloo": Q_beverloo, "Q_gas": Q_gas, "Q_terminal": Q_terminal,
           "Q_crewdson": Q_crewdson}
    for name, alpha_A in (("Q_altenkirch_m1", -1), ("Q_altenkirch_0", 0),
                          ("Q_altenkirch_p1", 1)):
        gamma = (mpmath.sqrt(D0) / (4 * rho_b * mpmath.sqrt(g))
                 * (K * eta / d ** 2) * ((1 - eps) / eps) ** 2
                 * (1 - alpha_A * (1 - eps) / eps))
        bracket = ((gamma ** 2 + 1) ** mpf(1.5) - (gamma ** 2 + cb) ** mpf(1.5)
                   + mpf(1.5) * gamma * (cb - 1))

        # sqrt(gamma^2 + x) - gamma without cancellation for gamma > 0
        if gamma > 0:
            def integrand(x, gamma=gamma):
                return x / (mpmath.sqrt(gamma ** 2 + x) + gamma)
        else:
            def integrand(x, gamma=gamma):
                return mpmath.sqrt(gamma ** 2 + x) - gamma
        bracket_q = mpf(1.5) * mp.quad(integrand, [cb, 1])
        dmax = max(dmax, check_agree("Altenkirch bracket(s=%s, alpha_A=%d)"
                                     % (s, alpha_A), bracket, bracket_q))
        C = pi / 6 * bracket / sb ** mpf(2.5)
        row[name] = C * rho_b * mpmath.sqrt(g) * D_B ** mpf(2.5)

    row["stokes_number"] = St
    row["k"] = k

    if not Q_gas <= min(Q_beverloo, Q_terminal):
        raise VerificationError("s=%s: Q_gas=%s exceeds min(Q_beverloo=%s, "
                                "Q_terminal=%s)" % (s, Q_gas, Q_beverloo,
                                                    Q_terminal))
    return row, dmax


TABLE1_KINDS = ["Q_beverloo", "Q_gas", "Q_terminal", "Q_crewdson",
                "Q_altenkirch_m1", "Q_altenkirch_0", "Q_altenkirch_p1",
                "stokes_number", "k"]


# ---------------------------------------------------------------------------

def main(argv):
    here = os.path.dirname(os.path.abspath(__file__))
    out_path = (argv[1] if len(argv) > 1 else
                os.path.join(here, os.pardir, "tests", "data",
                             "theory_reference.csv"))
    out_path = os.path.normpath(out_path)
    mp.dps = WORK_DPS
    t_start = time.time()
    rows = []
    summary = []

    # 1. v(a)
    dmax = mpf(0)
    for a_str in V_ARGS:
        a = round_sig(mpf(a_str))
        v = v_lambert(a)
        dmax = max(dmax, check_agree("v(%s)" % a_str, v, v_newton(a)))
        rows.append(("v", a, v))
    summary.append("v(a):    %2d values, max rel. diff Lambert W vs Newton "
                   "= %s" % (len(V_ARGS), mpmath.nstr(dmax, 3)))

    # 2. I(k)
    dmax = mpf(0)
    I_at = {}
    for j in I_EXPONENTS:
        k = round_sig(mpf(10) ** (mpf(j) / 4))
        Ik, d = I_checked(k)
        dmax = max(dmax, d)
        I_at[j] = (k, Ik)
        rows.append(("I", k, Ik))
    summary.append("I(k):    %2d values, max rel. diff quadrature vs closed "
                   "form = %s" % (len(I_EXPONENTS), mpmath.nstr(dmax, 3)))

    # small-k asymptotics: I = (4 sqrt2/5) sqrt(k) [1 - 5/(9 sqrt2) sqrt(k)
    # + O(k)]
    k, Ik = I_at[-56]
    ratio = Ik / (4 * mpmath.sqrt(2) / 5 * mpmath.sqrt(k))
    coef = (ratio - 1) / mpmath.sqrt(k)
    coef_exact = -5 / (9 * mpmath.sqrt(2))
    if not (abs(ratio - 1) <= mpmath.sqrt(k)
            and abs(coef - coef_exact) <= 10 * mpmath.sqrt(k)):
        raise VerificationError("small-k asymptotics violated: ratio-1 = %s"
                                % mpmath.nstr(ratio - 1, 10))
    summary.append("k=1e-14: I/((4 sqrt2/5) sqrt k) - 1 = %s = (%s) sqrt(k) "
                   "[expected -5/(9 sqrt2) = %s]"
                   % (mpmath.nstr(ratio - 1, 6), mpmath.nstr(coef, 10),
                      mpmath.nstr(coef_exact, 10)))

    # 3. Table I
    dmax = mpf(0)
    for s_str in TABLE1_SCALES:
        s = round_sig(mpf(s_str))
        row, d = table1_row(s)
        dmax = max(dmax, d)
        for kind in TABLE1_KINDS:
            rows.append((kind, s, row[kind]))
        summary.append("Table I s=%-8s k=%s  Q_gas=%s  Q_beverloo=%s  "
                       "Q_terminal=%s" % (s_str, mpmath.nstr(row["k"], 6),
                                          mpmath.nstr(row["Q_gas"], 10),
                                          mpmath.nstr(row["Q_beverloo"], 10),
                                          mpmath.nstr(row["Q_terminal"], 10)))
    summary.append("Table I: %d rows, Q_gas <= min(Q_beverloo, Q_terminal) "
                   "everywhere, max rel. diff of checks = %s"
                   % (len(TABLE1_SCALES), mpmath.nstr(dmax, 3)))

    with open(out_path, "w") as f:
        f.write("# generated by tools/gen_theory_reference.py with mpmath %s "
                "at mp.dps=%d; x: %d, value: %d significant digits\n"
                % (mpmath.__version__, WORK_DPS, X_DIGITS, VALUE_DIGITS))
        f.write("kind,x,value\n")
        for kind, x, value in rows:
            f.write("%s,%s,%s\n" % (kind, fmt_e(x, X_DIGITS),
                                    fmt_e(value, VALUE_DIGITS)))

    for line in summary:
        print(line)
    print("wrote %d rows to %s in %.1f s" % (len(rows), out_path,
                                            time.time() - t_start))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv))
    except VerificationError as exc:
        print("gen_theory_reference.py: verification FAILED: %s" % exc,
              file=sys.stderr)
        sys.exit(1)
