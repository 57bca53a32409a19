import json

import numpy as np
import pytest

from rewdecomp.studies.mujoco_table import across_envs
from rewdecomp.studies.mujoco_table.across_envs import (
    across_envs_markdown,
    detectable_shift,
    improvement_ci,
    mean_difference,
    normalised_pairs,
    probability_of_improvement,
    reference,
    score_profile,
    stratified_difference_ci,
    stratified_iqm_ci,
    stratified_permutation_p,
    stratified_power,
)
from rewdecomp.studies.mujoco_table.report import permutation_p, pooled_sections
from rewdecomp.studies.power import detectable_difference, permutation_power


def records(algo: str, env: str, values: list[float], **extra) -> list[dict]:
    return [
        {
            "algo": algo,
            "env": env,
            "seed": s,
            "status": "done",
            "best_return": v,
            "final_return": v,
            **extra,
        }
        for s, v in enumerate(values)
    ]


def test_reference_is_the_papers_figure_else_tianshous_else_an_error():
    assert reference("ppo", "Hopper-v5") == 2609.3
    assert reference("td3", "Walker2d-v5") == 3982.4  # tianshou's, no paper row
    with pytest.raises(ValueError, match="no published figure for hdtd3 on Hopper"):
        reference("hdtd3", "Hopper-v5")


def test_a_pair_is_scaled_by_its_first_learners_figure_else_its_seconds():
    assert across_envs.scale_algo("ppo", "hdppo") == "ppo"
    assert across_envs.scale_algo("mhppo", "hdppo") == "hdppo"  # the paper has no MH-PPO row
    with pytest.raises(ValueError, match="no published figure for mhtd3 or hdtd3"):
        across_envs.scale_algo("mhtd3", "hdtd3")
    results = []
    for env in ("Hopper-v5", "Walker2d-v5"):
        results += records("mhppo", env, [1.0, 2.0]) + records("hdppo", env, [3.0, 4.0])
    _, b = normalised_pairs(results, "mhppo", "hdppo")["Hopper-v5"]
    np.testing.assert_allclose(b, np.array([3.0, 4.0]) / 3263.5)
    text = "\n".join(pooled_sections(results))
    assert (
        "### HD-PPO − MH-PPO: best average test return, each run's divided by the paper's HD-PPO"
        in text
    )


def test_scores_are_divided_by_the_baselines_figure_and_thin_envs_dropped():
    results = (
        records("ppo", "Hopper-v5", [2609.3, 5218.6])
        + records("hdppo", "Hopper-v5", [2609.3, 2609.3, 7827.9])
        + records("ppo", "Walker2d-v5", [1.0, 2.0])
        + records("hdppo", "Walker2d-v5", [3.0])  # one run: no comparison on Walker2d
        + [{"algo": "ppo", "env": "Hopper-v5", "seed": 9, "status": "failed"}]
    )
    pairs = normalised_pairs(results, "ppo", "hdppo")
    assert list(pairs) == ["Hopper-v5"]
    a, b = pairs["Hopper-v5"]
    np.testing.assert_allclose(a, [1.0, 2.0])
    np.testing.assert_allclose(b, [1.0, 1.0, 3.0])


def test_a_run_counted_twice_or_mixed_budgets_are_refused():
    twice = records("ppo", "Hopper-v5", [1.0, 2.0]) * 2 + records("hdppo", "Hopper-v5", [1.0, 2.0])
    with pytest.raises(ValueError, match="Hopper-v5/ppo/0 appears twice"):
        normalised_pairs(twice, "ppo", "hdppo")
    mixed = records("ppo", "Hopper-v5", [1.0], steps=60_000) + [
        {**r, "seed": 1} for r in records("ppo", "Hopper-v5", [2.0], steps=1_000_000)
    ]
    with pytest.raises(ValueError, match=r"ppo on Hopper-v5 has runs of \[60000, 1000000\]"):
        normalised_pairs(mixed + records("hdppo", "Hopper-v5", [1.0, 2.0]), "ppo", "hdppo")


def test_the_difference_weights_envs_alike_and_its_interval_covers_it():
    pairs = [(np.zeros(10), np.ones(10)), (np.zeros(2), np.full(2, 3.0))]
    assert mean_difference(pairs) == pytest.approx(2.0)  # not (10 + 6) / 12
    rng = np.random.default_rng(1)
    noisy = [(rng.normal(0, 1, 8), rng.normal(0.5, 1, 8)) for _ in range(3)]
    low, high = stratified_difference_ci(noisy)
    assert low < mean_difference(noisy) < high
    assert stratified_difference_ci(noisy) == (low, high)  # seeded


def test_the_probability_of_improvement_counts_run_pairs_per_env():
    a, b = np.array([0.0, 1.0]), np.array([1.0, 2.0])
    assert probability_of_improvement([(a, b)]) == pytest.approx(3.5 / 4)  # one tie of four
    assert probability_of_improvement([(a, b), (b, a)]) == pytest.approx(0.5)
    assert probability_of_improvement([(a, a + 10)]) == 1.0
    rng = np.random.default_rng(2)
    noisy = [(rng.normal(0, 1, 6), rng.normal(0.5, 1, 6)) for _ in range(3)]
    low, high = improvement_ci(noisy)
    assert 0 <= low < probability_of_improvement(noisy) < high <= 1


def test_the_profile_is_the_share_above_each_score_with_envs_weighted_alike():
    taus = np.array([0.0, 1.5, 10.0])
    groups = [np.array([1.0, 2.0]), np.array([3.0, 4.0, 5.0, 6.0])]
    profile, low, high = score_profile(groups, taus)
    np.testing.assert_allclose(profile, [1.0, (0.5 + 1.0) / 2, 0.0])
    assert (low <= profile + 1e-12).all() and (profile <= high + 1e-12).all()
    np.testing.assert_allclose(low[[0, 2]], [1.0, 0.0])  # no resample moves the ends


def test_the_stratified_iqm_interval_resamples_within_envs():
    groups = [np.array([1.0, 1.0, 1.0]), np.array([5.0, 5.0, 5.0, 5.0])]
    # every resample keeps 3 ones and 4 fives (an unstratified one would not): no spread
    m, low, high = stratified_iqm_ci(groups)
    assert m == low == high
    m, low, high = stratified_iqm_ci([np.arange(10.0), np.arange(10.0) + 100])
    assert low <= m <= high and high - low > 0


def test_one_env_gives_the_two_sample_permutation_test():
    rng = np.random.default_rng(3)
    a, b = rng.normal(0, 1, 6), rng.normal(1, 1, 6)
    exact, _ = permutation_p(a, b)
    assert stratified_permutation_p([(a, b)]) == pytest.approx(exact, abs=0.01)
    separated = [(np.arange(10.0), np.arange(10.0) + 50) for _ in range(2)]
    assert stratified_permutation_p(separated) == pytest.approx(1 / (1 + across_envs.PERMUTATIONS))


def test_labels_swap_within_envs_only():
    # B is ahead by 1 in each env, but the envs' levels differ by 100: an unstratified test
    # would drown the gap in the envs' spread, the stratified one sees it
    rng = np.random.default_rng(4)
    pairs = [
        (level + rng.normal(0, 0.3, 8), level + 1 + rng.normal(0, 0.3, 8)) for level in (0, 100)
    ]
    assert stratified_permutation_p(pairs) < 0.01
    pooled_a = np.concatenate([a for a, _ in pairs])
    pooled_b = np.concatenate([b for _, b in pairs])
    assert permutation_p(pooled_a, pooled_b, reps=5_000, max_exact=0)[0] > 0.5


def test_the_simulated_power_holds_its_size_and_matches_one_env():
    assert stratified_power(0.0, [1.0, 2.0], [(10, 10), (10, 10)], reps=1_000) == pytest.approx(
        0.05, abs=0.02
    )
    powers = [stratified_power(s, [1.0, 1.0], [(5, 5), (5, 5)]) for s in (0.0, 0.5, 1.0, 2.0)]
    assert powers == sorted(powers) and powers[-1] > 0.95
    assert stratified_power(1.2, [1.0], [(6, 6)]) == pytest.approx(
        permutation_power(1.2, 6, 6), abs=0.06
    )


def test_the_detectable_shift_of_one_env_is_the_two_sample_one():
    assert detectable_shift([1.0], [(8, 8)]) == pytest.approx(
        detectable_difference(1.0, 8, 8), rel=0.1
    )
    # three envs alike: the mean over them has a third of one env's variance
    one = detectable_shift([1.0], [(10, 10)])
    three = detectable_shift([1.0, 1.0, 1.0], [(10, 10)] * 3)
    assert three == pytest.approx(one / np.sqrt(3), rel=0.15)
    assert detectable_shift([0.0, 0.0], [(5, 5), (5, 5)]) == float("inf")


def test_the_file_has_a_section_per_metric_and_needs_two_envs(tmp_path):
    results = []
    for env, level in (("Hopper-v5", 2609.3), ("Walker2d-v5", 3588.5)):
        results += records("ppo", env, [level, level * 1.1, level * 0.9])
        results += records("hdppo", env, [level * 1.2, level * 1.3, level * 1.1])
    text = across_envs_markdown(results, [("ppo", "hdppo")])
    assert "## HD-PPO − PPO: best average test return" in text
    assert "## HD-PPO − PPO: final test return" in text
    assert "| Hopper-v5 | 2609.3 | 1.000 ± 0.100 | 1.200 ± 0.100 | +0.200 | 3 / 3 |" in text
    assert "| HD-PPO − PPO | +0.200 [" in text
    both = across_envs_markdown(results, [("ppo", "hdppo"), ("hdppo", "ppo")])
    assert (
        both.startswith(text.split("\n# ")[0])
        and "# HD-PPO against PPO, PPO against HD-PPO" in both
    )
    # reversed, the scale is HD-PPO's paper figure: 0.2 x 2609.3 / 3263.5 and 0.2 x 3588.5 / 4688.0
    assert "## PPO − HD-PPO: final test return" in both and "| PPO − HD-PPO | -0.157 [" in both
    with pytest.raises(ValueError, match="at least two envs"):
        across_envs_markdown(records("ppo", "Hopper-v5", [1.0, 2.0]), [("ppo", "hdppo")])
    for env in ("hopper", "walker"):
        (tmp_path / env).mkdir()
    (tmp_path / "hopper" / "runs.json").write_text(json.dumps(results[:6]))
    (tmp_path / "walker" / "runs.json").write_text(json.dumps(results[6:]))
    out = tmp_path / "across.md"
    argv = [str(tmp_path / "hopper"), str(tmp_path / "walker"), "--pair", "ppo", "hdppo"]
    assert across_envs.main([*argv, "--out", str(out)]) == 0
    assert out.read_text() == text
    png = tmp_path / "figures" / "profiles.png"
    png.parent.mkdir()
    assert across_envs.main([*argv, "--out", str(out), "--figure", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (
        out.read_text()
        == text
        + "\n![performance profiles: the share of runs above each score](figures/profiles.png)\n"
    )
    with pytest.raises(FileNotFoundError, match=r"no runs\.json"):
        across_envs.main([str(tmp_path), "--pair", "ppo", "hdppo", "--out", str(out)])


def test_a_report_pools_the_pairs_with_a_published_baseline_over_two_envs():
    results = []
    for env in ("Hopper-v5", "Walker2d-v5"):
        for algo, level in (("td3", 1.0), ("mhtd3", 1.1), ("hdtd3", 1.2), ("ppo", 1.0)):
            results += records(algo, env, [level * 1000, level * 1100], steps=1000)
    results += records("hdppo", "Hopper-v5", [1.0, 2.0], steps=1000)  # one env only
    text = "\n".join(pooled_sections(results))
    assert "### MHTD3 − TD3: best average test return" in text
    assert "### HDTD3 − TD3: final test return" in text
    assert "HDTD3 − MHTD3" not in text, "MHTD3 has no published figure to scale by"
    assert "HD-PPO" not in text, "HD-PPO ran on one env"
    assert pooled_sections(records("ppo", "Hopper-v5", [1.0, 2.0])) == []
