"""The verdicts of proofs.json as a table: each claim in words and as MathML, its verdict in the words of
`auvpolar verify` (proofs.finding), the residual (derived minus claimed) as MathML and the reason."""
from .. import paths, proofs
from .page import Markup, code, esc, math


def _verdict(ob):
    word = proofs.finding(ob)
    return Markup(f'<span class="verdict-{word.replace(" ", "-")}">{esc(word)}</span>')


def _claim(ob):
    claim = ob["claim"]
    latex = claim.get("latex")
    return Markup(esc(claim["text"]) + (f"<br>{math(latex)}" if latex else ""))


def _residual(ob):
    res = ob.get("residual")
    if not res:
        return ""
    return math(res["latex"]) if res.get("latex") else code(res["sympy"])


def section(pg, obligations=None):
    obligations = proofs.load() if obligations is None else obligations
    pg.h2(f"Proof obligations ({paths.generated_dir().name}/proofs.json)", anchor="proofs")
    pg.p(proofs.summary_line(obligations) + " (refuted: a claim of the spec that the derivation disproves; does "
         "not hold: a property asked of every law that this law lacks; residual: derived minus claimed, or the "
         "value that decides the verdict).")
    rows = [[code(ob["id"]), ob["source"], ob["law"], _claim(ob), _verdict(ob), _residual(ob),
             proofs.reason(ob) if ob["verdict"] != "holds" else (ob.get("note") or "")]
            for ob in obligations]
    pg.table(["id", "source", "law", "claim", "verdict", "residual", "why"], rows, ident="verdicts")
