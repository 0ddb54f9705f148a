"""Chapter 4 of the thesis: which published column each accounting reproduces.

Tolerance 0.5 %: the thesis does not give its number of speed steps N; our CBR energies
move by under 0.01 % between N = 50 and N = 1000, and the published percentages agree
with our energies better than the published energies do (e.g. Table 4.4's 27.7782 % of
11.1989 MJ is 3.1108 MJ, against 3.1074 MJ printed beside it; we get 3.1111 MJ).
"""

import pytest

import aalrt

RUNS = aalrt.thesis_results()
SIX = RUNS[RUNS["table"] < 4.4]


@pytest.mark.parametrize("row", [r for _, r in RUNS.iterrows()],
                         ids=lambda r: f"T{r.table}-{r.from_station}->{r.to_station}")
def test_cbr_reproduces_published_cbr_under_thesis_accounting(row):
    p = aalrt.thesis_problem(row.from_station, row.to_station, accounting="thesis")
    res = aalrt.solve(p, "cbr")
    assert res.energy_J / 1e6 == pytest.approx(row.cbr_MJ, rel=5e-3)
    if row.table == 4.4:  # "RGBE (%)" is the CBR energy as % of KE
        assert res.energy_pct_of_ke == pytest.approx(row.pct_of_ke, rel=5e-3)


def test_thesis_accounting_makes_every_downhill_cbr_equal():
    """max(0, R) drops gravity's help downhill: -0.491 and -2.767 deg give the same CBR."""
    e = [aalrt.solve(aalrt.thesis_problem(a, b), "cbr").energy_J
         for a, b in [("Chemical Co.", "Mazoria"), ("Legehar", "Meskel square-1")]]
    assert e[0] == pytest.approx(e[1], rel=1e-12)


@pytest.mark.parametrize("row", [r for _, r in SIX.iterrows()],
                         ids=lambda r: f"{r.from_station}->{r.to_station}")
def test_published_iabc_column_matches_force_balance_optimum(row):
    """The IABC column sits at the force-balance optimum, not the thesis-accounting one."""
    fb = aalrt.solve(aalrt.thesis_problem(row.from_station, row.to_station,
                                          accounting="force-balance"), "dp").energy_J / 1e6
    th = aalrt.solve(aalrt.thesis_problem(row.from_station, row.to_station,
                                          accounting="thesis"), "dp").energy_J / 1e6
    if row.gradient_deg == 2.767:  # the steep climb: published IABC is 3.3 % under the optimum
        assert row.iabc_MJ == pytest.approx(fb, rel=0.04) and row.iabc_MJ < fb
    else:
        assert row.iabc_MJ == pytest.approx(fb, rel=3e-3)
    # under the accounting that reproduces the CBR column, the optimum is lower still
    assert th < row.iabc_MJ


def test_published_iabc_unreachable_under_thesis_accounting_on_the_climbs():
    """Meskel S-1 -> Legehar: the best any profile can do under the thesis ledger is
    0.633 MJ, about half the 1.1984 MJ the thesis reports for IABC."""
    best = aalrt.solve(aalrt.thesis_problem("Meskel square-1", "Legehar"), "dp").energy_J
    assert best / 1e6 < 0.55 * 1.1984
    best = aalrt.solve(aalrt.thesis_problem("Mazoria", "Chemical Co."), "dp").energy_J
    assert best / 1e6 < 0.85 * 3.2245


def test_improvement_column_is_percent_of_kinetic_energy():
    """Tables 4.1-4.3 head "Improvement [%]" what is IABC energy / KE (within 0.5 %)."""
    for _, row in SIX.iterrows():
        ke = aalrt.thesis_problem(row.from_station, row.to_station).kinetic_energy_J
        assert 100 * row.iabc_MJ * 1e6 / ke == pytest.approx(row.pct_of_ke, rel=5e-3)


def test_avg_rgbp_is_about_half_of_energy_over_time():
    for _, row in RUNS[RUNS["table"] == 4.4].iterrows():
        res = aalrt.solve(aalrt.thesis_problem(row.from_station, row.to_station), "cbr")
        ratio = row.avg_rgbp_kW / (res.avg_power_W / 1e3)
        assert 0.45 < ratio < 0.55
