"""The demos' `index.html`: the paper's demo shows every stimulus video next to the figures, the
evaluation, the batch, the exclusions and the analysis report (`write_index`); a side-by-side
design's demo its page, batch, exclusions, figures and report (`write_design_index`). Each is one
page that opens from the folder itself (every link relative, nothing fetched from elsewhere), so
the folder can be moved, zipped or served as is; both are written by `_write_page`.

Everything shown that came from simulated workers says so; texts from the corpus are escaped.
"""

from __future__ import annotations

import html
from pathlib import Path

from core.paths import write_text_atomically
from study.batch import balance_table

VIEWPORT = "<meta name='viewport' content='width=device-width, initial-scale=1'>"  # a phone shows it at its width
STYLE = """
body{font-family:sans-serif;max-width:82em;margin:1.5em auto;padding:0 1em;line-height:1.4;color:#222}
.simulated{background:#fff3cd;border:1px solid #e0c060;padding:.6em 1em;border-radius:4px}
table.stimuli{border-collapse:collapse}table.stimuli td,table.stimuli th{padding:4px;vertical-align:top}
table.stimuli th{font-weight:normal;color:#555;text-align:left}
video{width:100%;max-width:260px;display:block;background:#ddd;margin-bottom:3px}
td.sentence{max-width:16em;font-size:.9em}
pre{background:#f6f6f6;padding:.6em;overflow-x:auto;font-size:.85em}
.wide{overflow-x:auto;max-width:100%}
img{max-width:100%}iframe{width:100%;height:60em;border:1px solid #ccc}
"""


def write_index(out: Path, summary: dict, manifests: dict[str, dict], plan: dict) -> Path:
    """Write the paper's demo's OUT/index.html (a temporary name, then renamed); returns its path."""
    out = Path(out)
    e = html.escape
    write_preview(out, plan)
    return _write_page(out, "gesture-study demo", "the study of Yoon et al. (ICRA 2019), end to end", [
        f"<p class='simulated'><strong>{e(summary['simulated'])}.</strong> The batch was answered by "
        "simulated workers (a share of them careless, as crowds are), to show the study's steps and the "
        "analysis; the numbers below are not a finding.</p>",
        _stages(summary),
        "<h2 id='stimuli'>Stimuli: each sentence spoken and gestured by each method</h2>"
        "<p>Top of each cell: the stick figure (the paper's stimuli, the ones in the batch); below it: "
        "the simulated NAO. The files and their hashes are in <a href='stimuli_stick/manifest.json'>"
        "stimuli_stick/manifest.json</a> and <a href='stimuli_nao/manifest.json'>stimuli_nao/"
        "manifest.json</a>.</p>",
        _stimulus_table(manifests),
        PAGE_SECTION,
        "<h2 id='figures'>Figures</h2>"
        "<h3>Fig. 3: the pose space, poses along each principal component</h3>"
        "<p><img src='fig3_pca.png' alt='Fig. 3: poses along the principal components'></p>"
        "<h3>Fig. 5: the proposed model's poses and attention for a sentence</h3>"
        "<p><img src='fig5_attention.png' alt='Fig. 5: poses and attention'></p>"
        "<h3>Figure 6: mean ratings per method (simulated ratings)</h3>"
        "<p><img src='analysis/figure6.png' alt='Figure 6: mean ratings per method'></p>",
        f"<h2 id='corpus'>The corpus (Table I)</h2><p>{e(summary['corpus'])}</p>"
        f"<pre tabindex='0'>{e(summary['table_1_text'])}</pre>",
        f"<h2 id='evaluation'>Objective evaluation on the test split</h2><pre tabindex='0'>{e(_evaluation_text(out))}</pre>",
        _batch(plan),
        _responses(summary["responses"]),
        "<h2 id='analysis'>The analysis report (simulated ratings)</h2>"
        "<p><a href='analysis/report.html'>analysis/report.html</a> (also report.md and the tables as CSV "
        "in <a href='analysis/'>analysis/</a>)</p><iframe src='analysis/report.html' "
        "title='analysis report'></iframe>"])


def write_design_index(out: Path, summary: dict, report, plan, heading: str, effects: str) -> Path:
    """Write a side-by-side design's demo's OUT/index.html (`heading`: the study's title; `effects`:
    the simulated effects, in words); returns its path."""
    e = html.escape
    design, study_file = summary["design"], Path(summary["stimuli"]["study"]).name
    figures = sorted(p.name for p in report.files if p.suffix == ".png")
    exclusions = "".join(f"<li>{e(r)}: {n}</li>" for r, n in summary["responses"]["exclusions"].items()) or "<li>none</li>"
    write_preview(out, plan)
    return _write_page(Path(out), f"gesture-study demo: {design}", heading, [
        f"<p class='simulated'><strong>{e(summary['simulated'])}.</strong> Simulated participants with known "
        f"effects ({e(effects)}), a fifth of them careless, answered the batch; the numbers show the analysis, "
        "not a finding.</p>",
        f"<p>The steps, each a command of the toolkit:</p><table>{_stage_rows(summary)}</table>",
        PAGE_SECTION,
        f"<h2 id='batch'>The batch</h2><p>{len(plan.slots)} slots (the design's cycle: {plan.cycle}); the "
        f"study file: <a href='{e(study_file)}'>{e(study_file)}</a>; the plan: <a href='batch/batch.json'>batch.json"
        f"</a>.</p><pre tabindex='0'>{e(balance_table(plan))}</pre>",
        f"<h2 id='responses'>Responses</h2><p>{summary['responses']['participants']} simulated participants, "
        f"{summary['responses']['kept']} kept. Excluded for:</p><ul>{exclusions}</ul>",
        "<h2 id='figures'>Figures</h2>" + "".join(f"<p><img src='analysis/{e(f)}' alt='{e(f)}'></p>" for f in figures),
        "<h2 id='analysis'>The report</h2><p><a href='analysis/report.html'>analysis/report.html</a></p>"
        "<iframe src='analysis/report.html' title='analysis report'></iframe>"])


def _write_page(out: Path, title: str, heading: str, sections: list[str]) -> Path:
    """OUT/index.html: the head, the style, `heading` and the sections (a temporary name, then renamed)."""
    e = html.escape
    parts = [f"<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>{VIEWPORT}<title>{e(title)}</title>"
             f"<style>{STYLE}</style></head><body>", f"<h1>gesture-study demo: {e(heading)}</h1>", *sections,
             "</body></html>\n"]
    write_text_atomically(out / "index.html", "\n".join(parts))
    return out / "index.html"


def write_preview(out: Path, plan) -> Path:
    """OUT/page.html: slot 0's page as a participant sees it, its videos from OUT/batch/videos (a
    preview: its pages play and open their answers one after another, and it submits nothing)."""
    import json

    from study.designs import encode_page_data, get_design, page_html
    from study.pages import Pages
    from study.platforms import get_platform

    design = get_design(plan.design)
    data = Pages(plan, design, get_platform(plan.platform)).data(plan.slots[0])
    data["walkthrough"] = True  # a preview whose pages can be gone through (a platform's preview stops at the first)
    text = json.dumps(data).replace(json.dumps(plan.base_url + "/")[1:-1], "batch/videos/")
    write_text_atomically(out / "page.html", page_html(design, encode_page_data(json.loads(text))))
    return out / "page.html"


PAGE_SECTION = ("<h2 id='page'>The participant's page</h2><p>Slot 0's page (a preview: its videos play and open the "
                "answers, page after page; it submits nothing). As a participant, with answers recorded: "
                "<code>gesture-study serve --local batch</code> in this folder.</p>"
                "<iframe src='page.html' title='the participant page'></iframe>")


def _stage_rows(summary: dict) -> str:
    return "".join(f"<tr><td>{html.escape(s['stage'])}</td><td>{s['seconds']:.1f} s</td>"
                   f"<td>{'reused' if s['reused'] else 'made'}</td></tr>" for s in summary["stages"])


def _stages(summary: dict) -> str:
    rows = _stage_rows(summary)
    size = "--quick: the 2 shortest test sentences" if summary["quick"] else "the paper's 5 test sentences"
    return (f"<p>Run on the embedded defaults ({size}; corpus {summary['hours']:g} h, seed {summary['seed']}). "
            f"Its steps, each a command of the toolkit:</p><table>{rows}</table>")


def _stimulus_table(manifests: dict[str, dict]) -> str:
    stick = manifests["stick"]
    by_key = {(r, s["sentence_id"], s["method"]): s for r, m in manifests.items() for s in m["stimuli"]}
    methods = list(dict.fromkeys(s["method"] for s in stick["stimuli"]))
    head = "".join(f"<th>{html.escape(m.replace('_', ' '))}</th>" for m in methods)
    rows = []
    for sentence in stick["sentences"]:
        cells = []
        for method in methods:
            videos = []
            for renderer in manifests:
                entry = by_key.get((renderer, sentence["id"], method))
                if entry:
                    src = html.escape(f"stimuli_{renderer}/{entry['video']}")
                    videos.append(f"<video controls preload='metadata' src='{src}' data-duration='{entry['duration']}' "
                                  f"title='{html.escape(method)}, {renderer}'></video>")
            cells.append(f"<td>{''.join(videos)}</td>")
        rows.append(f"<tr><td class='sentence'><strong>{html.escape(sentence['id'])}</strong><br>"
                    f"{html.escape(sentence['text'])}</td>{''.join(cells)}</tr>")
    return f"<div class='wide' tabindex='0' role='region' aria-label='the stimuli'><table class='stimuli'><tr><th>sentence</th>{head}</tr>{''.join(rows)}</table></div>"


def _evaluation_text(out: Path) -> str:
    import json

    return json.loads((out / "evaluation.json").read_text())["table"]


def _batch(plan: dict) -> str:
    return ("<h2 id='batch'>The counterbalanced batch</h2>"
            f"<p>{len(plan.slots)} participant slots (one HIT each; the design's cycle is {plan.cycle} "
            f"participants), {len(plan.sentences)} sentences, methods {html.escape(', '.join(plan.methods))}. "
            "Files: <a href='batch/batch.json'>batch.json</a> (the plan), <a href='batch/input.csv'>input.csv</a>, "
            "<a href='batch/layout.html'>layout.html</a> (the page for the requester site), questions/ (one "
            "HTMLQuestion per slot), videos/ (the stimuli under opaque names). Try the page as a participant: "
            "<code>gesture-study serve --local batch</code> in this folder, then open the address it prints.</p>"
            f"<p>Each method's presentations by position:</p><pre tabindex='0'>{html.escape(balance_table(plan))}</pre>")


def _responses(responses: dict) -> str:
    reasons = "".join(f"<li>{html.escape(r)}: {n}</li>" for r, n in responses["exclusions"].items())
    rounds = ", ".join(f"{r['folder']} ({r['slots']} slots)" for r in responses["top_ups"]) or "none needed"
    return ("<h2 id='responses'>Responses and exclusions (simulated workers)</h2>"
            f"<p>{responses['participants']} simulated participants answered; {responses['kept']} were kept. "
            f"Top-up batches for the slots the exclusions emptied: {html.escape(rounds)}. "
            "The tidy table: <a href='responses/responses.csv'>responses/responses.csv</a>; who was excluded and "
            "why: <a href='responses/participants.csv'>responses/participants.csv</a>.</p>"
            f"<p>Exclusions by reason (a participant may have several):</p><ul>{reasons}</ul>")
