"""The human-evaluation section: validity, the participants before and after screening, their
style scores, rank frequencies with Friedman / Kendall's W and the named post-hoc test per group,
score correlations."""

from __future__ import annotations

from pathlib import Path

from mad_data.report import figures as fig
from mad_data.report.document import (
    Column,
    Figure,
    Formats,
    Paragraph,
    Section,
    Table,
    format_value,
)
from mad_data.report.inputs import Inputs
from mad_data.survey.humaneval import HumanEvalSection, analyse, read_humaneval

SCORE_NAMES = {"riskiness": "riskiness (R)", "human_likeness": "human-likeness (H)", "intelligence": "intelligence (I)"}


def humaneval_section(
    folder: Path, inputs: Inputs, formats: Formats, figures_dir: Path | None, dpi: int, options: HumanEvalSection
) -> Section:
    data = read_humaneval(folder, options)
    for path in data.files.values():
        inputs.note("humaneval", folder, path)
    result = analyse(data, options)
    section = Section("humaneval", "Human evaluation")
    f = lambda v, kind="float": format_value(v, kind, formats) or "–"
    validity = result["validity"]
    total, q1, q2 = validity["total"], validity["questionnaire_1"], validity["questionnaire_2"]
    scores = result["style_score"]["all"]
    text = (
        f"{total['after']} valid responses of {total['before']} after screening: {q1['after']} of {q1['before']} "
        f"for questionnaire 1 and {q2['after']} of {q2['before']} for questionnaire 2 (minimum answering time "
        f"{f(options.min_answer_time_q1_s, 'int')} s / {f(options.min_answer_time_q2_s, 'int')} s, "
        + (
            "every trap question answered as required"
            if options.max_trap_failures == 0
            else f"at most {options.max_trap_failures} failed trap question(s)"
        )
        + f"{', a driving licence' if options.require_licence else ''})."
    )
    if scores["n"]:
        text += (
            f" The participants' style scores averaged {f(scores['mean'])}; {scores['cautious']} scored below "
            f"{options.cautious_below:g} (cautious) and {scores['risky']} above {options.risky_above:g} (risky)."
        )
    section.add(Paragraph(text))
    section.numbers = result

    section.add(
        Table(
            "humaneval_validity",
            "Participants before and after the validity filters, per reason (a participant may fail several).",
            [
                Column("questionnaire", "questionnaire", "text"),
                Column("before", "before", "int"),
                Column("too_fast", "too fast", "int"),
                Column("trap_failed", "trap failed", "int"),
                Column("no_licence", "no licence", "int"),
                Column("no_part_ii", "no Part II", "int"),
                Column("after", "valid", "int"),
            ],
            [
                [name, c["before"], c["too_fast"], c["trap_failed"], c["no_licence"], c["no_part_ii"], c["after"]]
                for name, c in (("1 (rankings)", q1), ("2 (scores)", q2), ("both", total))
            ],
        )
    )
    section.add(_participants_table(result["demographics_before_screening"], result["demographics"]))
    s = result["style_score"]
    section.add(
        Table(
            "humaneval_style_score",
            f"Style score S = Σ risky options − Σ cautious options (negatively worded items "
            f"{'negated' if options.negative_items == 'negate' else 'reverse-keyed'}); cautious: "
            f"S < {options.cautious_below:g}, risky: S > {options.risky_above:g}.",
            [
                Column("questionnaire", "questionnaire", "text"),
                Column("n", "n", "int"),
                Column("mean", "mean"),
                Column("sd", "sd"),
                Column("median", "median", decimals=1),
                Column("min", "min", "int"),
                Column("max", "max", "int"),
                Column("cautious", "cautious", "int"),
                Column("intermediate", "intermediate", "int"),
                Column("risky", "risky", "int"),
            ],
            [
                [
                    name,
                    d["n"],
                    d["mean"],
                    d["sd"],
                    d["median"],
                    d["min"],
                    d["max"],
                    d["cautious"],
                    d["intermediate"],
                    d["risky"],
                ]
                for name, d in (("1", s["questionnaire_1"]), ("2", s["questionnaire_2"]), ("both", s["all"]))
            ],
            notes=[f"{s['incomplete']} valid participant(s) left an indicator unanswered and have no S."]
            if s["incomplete"]
            else [],
        )
    )
    if figures_dir is not None and s["all"]["n"]:
        fig.style_score_histogram(figures_dir, s["histogram"], options.cautious_below, options.risky_above, dpi)
        section.add(
            Figure(
                "humaneval_style_score",
                "Distribution of the participants' style score S (points), with the category thresholds.",
            )
        )

    groups = result["groups"]
    if groups:
        section.heading("Questionnaire 1: riskiness rankings (1 = most risky)")
        for g in groups:
            friedman = g["friedman"]
            least = max(g["frequencies"], key=lambda r: r["mean_rank"] or 0) if g["n"] else None
            if least:
                section.add(
                    Paragraph(
                        f"{g['group'].capitalize()} group ({', '.join(g['clips'])}; n = {g['n']}): {least['clip']} was "
                        f"ranked least risky (mean rank {f(least['mean_rank'])}); Friedman χ² = "
                        f"{f(friedman['statistic'], 'stat')}, df = {friedman['df']}, p {_p(friedman['p_value'], formats)}, "
                        f"Kendall's W = {f(friedman['kendalls_w'], 'stat')}."
                    )
                )
        widest = max(len(g["clips"]) for g in groups)
        section.add(
            Table(
                "humaneval_rank_frequencies",
                "How many participants gave each clip each rank (1 = most risky), and the mean rank; beside it "
                "the mean ranking in the paper's direction (k + 1 − mean rank, k clips in the group: higher = "
                'more risky, as the paper\'s figure reads "higher rankings indicate higher riskiness").',
                [
                    Column("group", "group", "text"),
                    Column("clip", "clip", "text"),
                    *[Column(f"rank_{r}", f"rank {r}", "int") for r in range(1, widest + 1)],
                    Column("mean_rank", "mean rank (1 = most risky)"),
                    Column("paper_ranking", "mean ranking, paper's direction (higher = more risky)"),
                ],
                [
                    [
                        g["group"],
                        row["clip"],
                        *[row["counts"][r] if r < len(row["counts"]) else None for r in range(widest)],
                        row["mean_rank"],
                        None if row["mean_rank"] is None else len(g["clips"]) + 1 - row["mean_rank"],
                    ]
                    for g in groups
                    for row in g["frequencies"]
                ],
            )
        )
        section.add(
            Table(
                "humaneval_friedman",
                "Friedman test per group with Kendall's W = χ² / (n (k − 1)).",
                [
                    Column("group", "group", "text"),
                    Column("n", "n", "int"),
                    Column("k", "clips", "int"),
                    Column("statistic", "χ²", "stat"),
                    Column("df", "df", "int"),
                    Column("p_value", "p", "p"),
                    Column("kendalls_w", "W", "stat"),
                ],
                [
                    [
                        g["group"],
                        g["n"],
                        g["friedman"]["k"],
                        g["friedman"]["statistic"],
                        g["friedman"]["df"],
                        g["friedman"]["p_value"],
                        g["friedman"]["kendalls_w"],
                    ]
                    for g in groups
                ],
            )
        )
        posthoc = result["posthoc"]
        section.add(Paragraph(_posthoc_sentence(posthoc, options)))
        section.add(
            Table(
                f"humaneval_{posthoc['test']}",
                f"Post-hoc test: {_posthoc_caption(posthoc)}; r: matched-pairs rank-biserial correlation "
                f"of rank(a) − rank(b) (positive: a ranked less risky).",
                [
                    Column("group", "group", "text"),
                    Column("a", "a", "text"),
                    Column("b", "b", "text"),
                    Column("n", "n", "int"),
                    Column("mean_rank_a", "mean rank a"),
                    Column("mean_rank_b", "mean rank b"),
                    Column(
                        "statistic", posthoc["statistic"], "stat", decimals=1 if posthoc["test"] == "wilcoxon" else None
                    ),
                    Column("p_value", "p", "p"),
                    Column("p_adjusted", "p (Holm)" if posthoc["adjustment"] == "holm" else "p (adjusted)", "p"),
                    Column("rank_biserial", "r", "stat"),
                    Column("more_risky", "more risky", "text"),
                    Column("significant", "significant", "bool"),
                ],
                [
                    [
                        p["group"],
                        p["a"],
                        p["b"],
                        p["n"],
                        p["mean_rank_a"],
                        p["mean_rank_b"],
                        p["statistic"],
                        p["p_value"],
                        p["p_adjusted"],
                        p["rank_biserial"],
                        p["more_risky"],
                        p["significant"],
                    ]
                    for g in groups
                    for p in g["pairwise"]
                ],
            )
        )
        _disagreement_blocks(section, result, options, formats)
        if figures_dir is not None:
            fig.rank_bars(figures_dir, [{**g, "k": len(g["clips"])} for g in groups], dpi)
            section.add(
                Figure(
                    "humaneval_ranks",
                    "Share of participants (%) giving each clip each riskiness rank, per group (rank 1 = most risky).",
                )
            )

    correlations = result["scores"]
    if correlations:
        section.heading("Questionnaire 2: scores (0–10)")
        section.add(
            Table(
                "humaneval_scores",
                "Mean scores per clip (0–10), sd in the next column.",
                [
                    Column("clip", "clip", "text"),
                    Column("n", "n", "int"),
                    Column("riskiness_mean", "riskiness"),
                    Column("riskiness_sd", "sd"),
                    Column("human_likeness_mean", "human-likeness"),
                    Column("human_likeness_sd", "sd"),
                    Column("intelligence_mean", "intelligence"),
                    Column("intelligence_sd", "sd"),
                ],
                [
                    [
                        c["clip"],
                        c["n"],
                        c["riskiness_mean"],
                        c["riskiness_sd"],
                        c["human_likeness_mean"],
                        c["human_likeness_sd"],
                        c["intelligence_mean"],
                        c["intelligence_sd"],
                    ]
                    for c in correlations["per_clip"]
                ],
            )
        )
        section.add(_correlation_table(correlations, options, formats))
        if figures_dir is not None and correlations["ratings"]:
            fig.correlation_matrix(figures_dir, correlations["pairs"], SCORE_NAMES, dpi, lambda p: _p(p, formats))
            section.add(
                Figure(
                    "humaneval_correlations",
                    "Correlations of riskiness (R), human-likeness (H) and intelligence (I) scores with p-values.",
                )
            )
    return section


def _correlation_table(correlations: dict, options: HumanEvalSection, formats: Formats) -> Table:
    """The repeated-measures correlations first (the participant is the unit that repeats), the
    one within participant and clip beside them, Pearson last and labelled as what it assumes."""
    level = format_value(options.confidence * 100, "float", formats, 0)
    return Table(
        "humaneval_correlations",
        f"Correlations between the scores, {correlations['ratings']} ratings of {correlations['participants']} "
        f"participants ({correlations['clips']} clips each rated by every participant): first the "
        f"repeated-measures correlation r_rm (Bakdash & Marusich 2017; one intercept per participant), then "
        f"r_rm with one intercept per participant and per clip (the partial correlation given both), and last "
        f"Pearson r over all ratings, which treats the {correlations['ratings']} ratings as independent "
        f"observations (pseudo-replicated: a participant's ratings are not independent); {level} % intervals.",
        [
            Column("a", "a", "text"),
            Column("b", "b", "text"),
            Column("n", "ratings", "int"),
            Column("rmcorr_r", "r_rm (participant)", "stat"),
            Column("rmcorr_df", "df", "int"),
            Column("rmcorr_ci_low", "CI low", "stat"),
            Column("rmcorr_ci_high", "CI high", "stat"),
            Column("rmcorr_p", "p_rm", "p"),
            Column("rmcorr_clip_r", "r_rm (participant, clip)", "stat"),
            Column("rmcorr_clip_df", "df", "int"),
            Column("rmcorr_clip_p", "p", "p"),
            Column("pearson_r", "Pearson r (ratings independent)", "stat"),
            Column("pearson_ci_low", "CI low", "stat"),
            Column("pearson_ci_high", "CI high", "stat"),
            Column("pearson_p", "Pearson p (ratings independent)", "p"),
        ],
        [
            [
                SCORE_NAMES[p["a"]],
                SCORE_NAMES[p["b"]],
                p["n"],
                p["rmcorr_r"],
                p["rmcorr_df"],
                p["rmcorr_ci_low"],
                p["rmcorr_ci_high"],
                p["rmcorr_p"],
                p["rmcorr_clip_r"],
                p["rmcorr_clip_df"],
                p["rmcorr_clip_p"],
                p["pearson_r"],
                p["pearson_ci_low"],
                p["pearson_ci_high"],
                p["pearson_p"],
            ]
            for p in correlations["pairs"]
        ],
    )


TEST_LABELS = {"wilcoxon": "Wilcoxon (Holm)", "conover": "Conover (Holm)", "nemenyi": "Nemenyi"}


def _disagreement_blocks(section: Section, result: dict, options: HumanEvalSection, formats: Formats) -> None:
    """The pairs whose verdict at alpha depends on the post-hoc test, with all three p."""
    flips = result.get("posthoc_disagreements") or []
    if not flips:
        section.add(Paragraph(f"The three post-hoc tests agree on every pair's verdict at alpha = {options.alpha:g}."))
        return
    listed = "; ".join(
        f"{d['group']} {d['a']} vs {d['b']}: "
        + ", ".join(f"{TEST_LABELS[t]} p {_p(p, formats)}" for t, p in d["p_adjusted_by_test"].items())
        for d in flips
    )
    section.add(
        Paragraph(
            f"The post-hoc tests disagree at alpha = {options.alpha:g} on {len(flips)} pair(s), so the verdict "
            f"there depends on the choice of test, not only on the data: {listed}."
        )
    )
    section.add(
        Table(
            "humaneval_posthoc_disagreements",
            f"Pairs whose verdict at alpha = {options.alpha:g} differs between the post-hoc tests: the adjusted p "
            "of each (Wilcoxon and Conover Holm-adjusted as configured, Nemenyi single-step).",
            [
                Column("group", "group", "text"),
                Column("a", "a", "text"),
                Column("b", "b", "text"),
                *[Column(f"p_{t}", f"p {TEST_LABELS[t]}", "p") for t in ("wilcoxon", "conover", "nemenyi")],
            ],
            [
                [d["group"], d["a"], d["b"], *[d["p_adjusted_by_test"][t] for t in ("wilcoxon", "conover", "nemenyi")]]
                for d in flips
            ],
        )
    )


def _p(value, formats: Formats) -> str:
    text = format_value(value, "p", formats)
    if text is None:
        return "= –"
    return text if text.startswith("<") else f"= {text}"


def _posthoc_caption(posthoc: dict) -> str:
    how = {
        "wilcoxon": "paired by participant, one pair at a time",
        "conover": "on the Friedman ranks of all the group's clips",
        "nemenyi": "on the Friedman mean ranks of all the group's clips",
    }[posthoc["test"]]
    adjusted = (
        f"Holm-adjusted {posthoc['adjustment_scope']}"
        if posthoc["adjustment"] == "holm"
        else "single-step, its p holds the family-wise error (no further adjustment)"
    )
    return f"{posthoc['name']} (`{posthoc['function']}`), {how}, {adjusted}"


def _posthoc_sentence(posthoc: dict, options: HumanEvalSection) -> str:
    others = ", ".join(t for t in posthoc["options"] if t != posthoc["test"])
    return (
        f'Post-hoc test (option `posthoc = "{posthoc["test"]}"`): {_posthoc_caption(posthoc)}; '
        f"significant: adjusted p < {options.alpha:g}. The other choices are {others}."
    )


def _participants_table(before: dict, after: dict) -> Table:
    """Gender (%), age and licences of all participants and of the valid ones, per questionnaire."""
    genders = sorted({g for d in (*before.values(), *after.values()) for g in d["gender"]})
    rows = []
    for stage, demo in (("all", before), ("valid", after)):
        for name, d in (("1", demo["questionnaire_1"]), ("2", demo["questionnaire_2"]), ("both", demo["all"])):
            rows.append(
                [
                    stage,
                    name,
                    d["n"],
                    *[d["gender"].get(g, {}).get("pct", 0.0 if d["n"] else None) for g in genders],
                    d["age"]["min"],
                    d["age"]["max"],
                    d["age"]["mean"],
                    d["licence"],
                ]
            )
    return Table(
        "humaneval_participants",
        "Participants before (all) and after screening (valid): gender (%), age (years), driving licences.",
        [
            Column("screening", "participants", "text"),
            Column("questionnaire", "questionnaire", "text"),
            Column("n", "n", "int"),
            *[Column(f"{g}_pct", g, unit="%", decimals=1) for g in genders],
            Column("age_min", "age min", "int"),
            Column("age_max", "age max", "int"),
            Column("age_mean", "age mean", decimals=1),
            Column("licence", "licence", "int"),
        ],
        rows,
    )
