"""The distributed scheme's designer: a scenario written from A, B, a graph, U, Q and R
alone runs to a verdict, and what the designer proposes passes the exact checks it is
designed for (docs/theory.md §6.4)."""

from __future__ import annotations

from fractions import Fraction

import pytest
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st

from certify.analysis.graph import analyse_graph, spectral_enclosure
from certify.campaigns.strategies import scenario_documents
from certify.certificate import Status
from certify.design import design, designed_from_dict
from certify.design.dmpc import BETA_SAFETY
from certify.dmpc.certificates import certify_mode_decrease, certify_terminal_admissible, certify_tightened_inputs
from certify.input.examples import example_text
from certify.input.scenario import loads_scenario
from certify.trusted.core.errors import ScenarioError


def _thesis_text() -> str:
    """dmpc5_designed under the thesis' variant (Δ designed too) with the thesis' N = 10."""
    return (
        example_text("dmpc5_designed").replace('[dmpc]\nvariant = "corrected"\n', "").replace("horizon = 30", "horizon = 10")
    )


def _claims(s):
    an = analyse_graph(s.graph)
    enc = spectral_enclosure(s.graph, an.algebraic_connectivity, an.lambda_max)
    return (
        certify_mode_decrease(s, enc),
        certify_terminal_admissible(s),
        certify_tightened_inputs(s),
    )


def test_the_designed_five_agents_pass_what_the_designer_claims():
    s = design(loads_scenario(_thesis_text()))
    assert s.variant == "thesis" and s.K is not None and s.S2 is not None
    assert s.canonical["design"]["generated_from"]["construction"] == "lmi_modified_riccati"
    mode, (adm, bmax2), tight = _claims(s)
    assert mode.status is Status.PASS and adm.status is Status.PASS and tight.status is Status.PASS
    # β_s is 9/10 of the largest admissible value (exactly at most, within 0.2 % of it)
    assert bmax2 is not None and s.beta_s is not None
    assert s.beta_s**2 <= BETA_SAFETY**2 * bmax2
    assert s.beta_s**2 >= (BETA_SAFETY * Fraction(998, 1000)) ** 2 * bmax2


def test_given_values_are_kept():
    text = _thesis_text().replace("[simulation]", "[dmpc]\nbeta_s = 0.5\ndelta = 0.05\n\n[simulation]")
    s = design(loads_scenario(text))
    assert s.beta_s == Fraction(1, 2) and set(s.delta or ()) == {Fraction(1, 20)}
    assert "beta_s" not in s.canonical["design"]["generated_from"]


def test_a_system_no_gain_can_stabilise_is_refused_naming_the_design():
    """B = 0: no K moves the disagreement modes, and the LMI has no solution."""
    text = _thesis_text().replace(
        "B = [[-0.1, 0.1], [0.1, -0.2], [0, -0.3], [0.08, 0.1], [0.2, 0.08]]", "B = [[0, 0], [0, 0], [0, 0], [0, 0], [0, 0]]"
    )
    text = text.replace(
        "A = [[0.8, 0.1, 0.1, 0, 0],", "A = [[1, 0, 0, 0, 0],"
    )  # 1 is then a double eigenvalue on the circle for the modes
    with pytest.raises(ScenarioError) as err:
        design(loads_scenario(text))
    assert err.value.field in ("design", "agents.A", "agents.B")


@settings(max_examples=8, deadline=None, suppress_health_check=list(HealthCheck))
@given(scenario_documents("dmpc", max_agents=4), st.booleans())
def test_whatever_the_designer_proposes_passes_its_exact_checks(doc, keep_beta):
    """Random semi-stable agents and connected graphs: either the designer says why it
    found nothing (a ScenarioError naming the field), or its K, S2, β_s and Δ pass
    dmpc.mode_decrease, dmpc.terminal_admissible and dmpc.tightened_inputs exactly."""
    n = len(doc["agents"]["A"])
    doc["design"] = {"Q": [[int(i == j) for j in range(n)] for i in range(n)], "R": [[1]]}
    doc["dmpc"] = {"beta_s": doc["dmpc"]["beta_s"]} if keep_beta else {}
    try:
        s = designed_from_dict(doc)
    except ScenarioError as exc:
        note(str(exc))
        assert exc.field in ("design", "dmpc.beta_s", "dmpc.delta")
        return
    mode, (adm, _b), tight = _claims(s)
    assert mode.status is Status.PASS, mode.reason
    assert tight.status is Status.PASS, tight.reason
    if not keep_beta:
        assert adm.status is Status.PASS, adm.reason


@settings(max_examples=8, deadline=None, suppress_health_check=list(HealthCheck))
@given(scenario_documents("dmpc", max_agents=4))
def test_the_designer_serves_the_corrected_variant(doc):
    """With variant = "corrected" the designer proposes K, S2 and β_s (no Δ: the variant
    has none); they pass dmpc.mode_decrease and dmpc.terminal_admissible exactly, and the
    automatic θ puts the reference start inside Ω (dmpc.reference)."""
    from certify.dmpc.corrected import certify_reference
    from certify.trusted.dmpc.corrected import reference

    n = len(doc["agents"]["A"])
    doc["design"] = {"Q": [[int(i == j) for j in range(n)] for i in range(n)], "R": [[1]]}
    doc["dmpc"] = {"variant": "corrected"}
    try:
        s = designed_from_dict(doc)
    except ScenarioError as exc:
        note(str(exc))
        assert exc.field in ("design", "dmpc.beta_s")
        return
    assert s.variant == "corrected" and s.delta is None and "delta" not in s.canonical["dmpc"]
    an = analyse_graph(s.graph)
    enc = spectral_enclosure(s.graph, an.algebraic_connectivity, an.lambda_max)
    assert certify_mode_decrease(s, enc).status is Status.PASS
    assert certify_terminal_admissible(s)[0].status is Status.PASS
    assert certify_reference(s, reference(s)).status is Status.PASS


def test_reading_a_designed_scenario_runs_no_solver():
    """Reading is validation only: the draft comes back with no solver imported, and the
    design stage (certify.design.design) is where the LMI runs."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from certify.input.examples import example_text\n"
        "from certify.input.scenario import Draft, loads_scenario\n"
        "d = loads_scenario(example_text('dmpc5_designed'))\n"
        "assert isinstance(d, Draft), type(d)\n"
        "heavy = sorted(m for m in sys.modules if m.split('.')[0] in ('cvxpy', 'clarabel', 'scipy', 'numpy')"
        " or m.startswith(('certify.design', 'certify.analysis', 'certify.dmpc')))\n"
        "print('IMPORTED', heavy)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "IMPORTED []" in proc.stdout, proc.stdout
    s = design(loads_scenario(example_text("dmpc5_designed")))
    assert s.K is not None and s.canonical["design"]["generated_from"]["construction"] == "lmi_modified_riccati"


def test_the_rounding_note_is_only_for_an_s2_given_to_three_decimals() -> None:
    """dmpc.s2_lyapunov on a tool-designed S2 said "the printed S2 has 3 decimals; the defect
    is of rounding size" for a defect of −11: the note is for the thesis' printed S2 only."""
    from certify.input.examples import example_text
    from certify.input.scenario import loads_scenario
    from certify.pipeline import run_certificates

    for name, noted in (("dmpc5_designed", False), ("dmpc5", True)):
        r = run_certificates(loads_scenario(example_text(name)))
        c = next(c for c in r.certificates if c.id == "dmpc.s2_lyapunov")
        assert c.status.value == "FAIL" and ("3 decimals" in c.reason) is noted, name
