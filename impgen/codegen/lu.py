"""C of the J·x = b solve that runs between the two halves of a square impedance law.

Gaussian elimination with partial pivoting, unrolled for the fixed n over scalar locals,
planned at generation time on J's structure (which entries are exactly zero or constant
whatever q): a row takes part in the pivot choice and the elimination of a column only
where its entry can be nonzero, and the columns are eliminated in the order that needs
the fewest operations. Row exchanges are exact arithmetic blends (x·1 + y·0) on one
floating-point comparison, so there is no data-dependent branch and the run time does not
depend on the data. Results equal those of dense partial pivoting on the same column
order: a skipped operation is one whose operand is an exact zero.
"""

import re

from ..law.lu_plan import plan

__all__ = ["c_kernel"]


def c_kernel(P, n, threshold, pattern, real, notes=None, threshold_note=None):
    """Lines of ``static int <P>_lu_solve<n>(const T *J, const T *b, T *x)``: J
    column-major n×n, b (n); returns 1 and x = J⁻¹·b when the Hadamard ratio
    |det J| / Π_j ‖J_j‖ is at least ``threshold``, else 0 and x = 0. ``real``: the
    :class:`impgen.codegen.real.Real` of the numbers, T its C type. ``notes``:
    {(row, column) of J: text} of constant entries, ``threshold_note`` the threshold's
    (codegen.provenance), written as comments."""
    w = _Kernel(P, n, pattern, real, notes or {})
    w.opening(threshold)
    head = len(w.out)
    w.declare()
    for k in range(n):
        rows = [s for s in range(k, n) if w.cell(s, k) is not None]
        if not rows:  # structurally singular: det stays 0, the final test returns 0
            w.out.append(f"  det = {w.zero};")
            break
        rows = w.pivot(k, rows)
        w.eliminate(k, rows)
    w.solve(threshold, threshold_note)
    body = re.sub(r"/\*.*?\*/", "", "\n".join(w.out), flags=re.S)  # the code, not comments
    scratch = "".join(f", {v}" for v in "mtulcd" if re.search(rf"\b{v}\b", body))
    w.out.insert(head, f"  {w.T} det = {w.one}, colsq = {w.one}, inv[{n}]{scratch};")
    return w.out


class _Kernel:
    """The kernel's C lines (``out``) as they are written. A cell (r, k) is original row r,
    kernel column k (J's column ``cols[k]``; column n is b); ``value`` names each cell that
    is not an exact zero, ``slot[s]`` the original row whose cells slot s holds now."""

    def __init__(self, P, n, pattern, real, notes):
        self.n, self.pattern, self.notes = n, pattern, notes
        self.T, self.zero, self.one, self.real = real.type, real.zero, real.one, real
        self.fabs, self.fmax = real.call("fabs", P), real.call("fmax", P)
        self.P, self.cols = P, plan(pattern)
        self.value, self.out, self.slot = {}, [], list(range(n))

    def lit(self, value):
        """A literal, unparenthesised (it stands alone after "=" or ">=")."""
        text = self.real.literal(value)
        return text[1:-1] if text.startswith("(") else text

    def cell(self, s, k):
        return self.value.get((self.slot[s], k))

    def define(self, s, k):
        """The cell's name; a cell that was an exact zero becomes a variable here."""
        key = (self.slot[s], k)
        if key not in self.value:
            self.value[key] = f"a{key[0]}_{key[1]}"
            self.out.append(f"  {self.T} {self.value[key]} = {self.zero};")
        return self.value[key]

    def blend(self, p, q):
        """p·c + q·d with exact zeros left out (zero when both are)."""
        terms = [f"{x} * {w}" for x, w in ((p, "c"), (q, "d")) if x is not None]
        return " + ".join(terms) if terms else self.zero

    def opening(self, threshold):
        """The comment and the signature."""
        n, T = self.n, self.T
        self.out += [
            f"/* Solves J.x = b for the {n}x{n} J (column-major) by Gaussian elimination with",
            " * partial pivoting. Returns 1 (and x) when |det J| / prod_j ||J_j|| >=",
            f" * {threshold!r} (J regular), else 0 and x = 0. Straight-line code over locals,",
            " * planned on the structure of J: entries that are zero for every q take no "
            "part,",
            f" * and the columns go in the order {', '.join(map(str, self.cols))}. Row "
            "exchanges are",
            " * exact arithmetic blends on one comparison; the only branch is the final test. */",
            f"static int {self.P}_lu_solve{n}(const {T} *J, const {T} *b, {T} *x) {{",
        ]

    def declare(self):
        """The cells read from J (constant ones as literals, with their comments) and b,
        and colsq = Π_j ‖J_j‖²."""
        n, cols = self.n, self.cols
        for r in range(n):
            row, said = [], []
            for k in range(n + 1):
                c = None if k == n else self.pattern[r][cols[k]]
                if c == 0.0:
                    continue
                self.value[(r, k)] = f"a{r}_{k}"
                src = f"b[{r}]" if k == n else (
                    f"J[{r + n * cols[k]}]" if c is None else self.lit(c))
                row.append(f"a{r}_{k} = {src}")
                if c is not None and (r, cols[k]) in self.notes:
                    said.append(f"a{r}_{k}: {self.notes[(r, cols[k])]}")
            self.out.append(f"  {self.T} {', '.join(row)};"
                            + (f"  /* {'; '.join(said)} */" if said else ""))
        for k in range(n):
            terms = [f"{self.value[(r, k)]} * {self.value[(r, k)]}" for r in range(n)
                     if (r, k) in self.value]
            self.out.append(f"  colsq *= {' + '.join(terms) if terms else self.zero};")

    def pivot(self, k, rows):
        """Bring the largest |cell| of column k among slots ``rows`` (those that can be
        nonzero there) to slot k by blends on one comparison each; returns the rows with
        slot k first."""
        f = rows[0]
        self.slot[k], self.slot[f] = self.slot[f], self.slot[k]
        rows = [k] + rows[1:]  # the slot left at f had a zero here
        T, out = self.T, self.out
        if len(rows) > 1:
            out.append(f"  m = {self.fabs}({self.cell(k, k)});")
        for s in rows[1:]:
            out += [f"  t = {self.fabs}({self.cell(s, k)});", f"  c = ({T})(t > m);",
                    f"  d = {self.one} - c;"]
            for j in range(k, self.n + 1):
                a_k, a_s = self.cell(k, j), self.cell(s, j)
                if a_k is None and a_s is None:
                    continue
                new_k, new_s = self.blend(a_s, a_k), self.blend(a_k, a_s)
                out += [f"  u = {new_k};", f"  {self.define(s, j)} = {new_s};",
                        f"  {self.define(k, j)} = u;"]
            out.append(f"  m = {self.fmax}(t, m);")
        return rows

    def eliminate(self, k, rows):
        """det *= the pivot; column k eliminated from the other ``rows``."""
        pivot = self.cell(k, k)
        self.out += [f"  det *= {pivot};", f"  inv[{k}] = {self.one} / {pivot};"]
        right = [j for j in range(k + 1, self.n + 1) if self.cell(k, j) is not None]
        for s in rows[1:]:
            self.out.append(f"  l = {self.cell(s, k)} * inv[{k}];")
            self.out += [f"  {self.define(s, j)} -= l * {self.cell(k, j)};" for j in right]

    def solve(self, threshold, note):
        """The regularity test (x = 0 and 0 when it fails; ``note``: the threshold's
        comment), back substitution, return 1."""
        n, zero, bound = self.n, self.zero, self.lit(threshold * threshold)
        said = f"  /* the square of {note} */" if note else ""
        self.out += [
            f"  if (!(det != {zero} && det * det >= {bound} * colsq)) {{{said}",
            "    int i;",
            f"    for (i = 0; i < {n}; ++i) x[i] = {zero};",
            "    return 0;",
            "  }"]
        for k in reversed(range(n)):
            terms = "".join(f" - {self.cell(k, j)} * x[{self.cols[j]}]"
                            for j in range(k + 1, n) if self.cell(k, j) is not None)
            rhs = self.cell(k, n) or zero
            self.out.append(f"  x[{self.cols[k]}] = ({rhs}{terms}) * inv[{k}];")
        self.out += ["  return 1;", "}"]
