# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.6
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Analysing a gesture rating study
#
# The analysis of the paper's Section V-C, and what it left out, on a tidy responses table
# (one row per answered item). Until real studies exist this notebook runs on **simulated**
# responses shaped like the paper's study: 5 methods, 2 sentences per participant, 46
# participants kept. To analyse a real study, set `RESPONSES` to its table (CSV or Parquet).

# %%
# %matplotlib inline
import analysis

RESPONSES = None  # e.g. "responses.parquet"
if RESPONSES is None:
    responses = analysis.simulate_ratings(participants=46, seed=0)
    print("SIMULATED responses:", responses.attrs["settings"]["procedure"])
else:
    responses = analysis.read_responses(RESPONSES)
responses.head()

# %% [markdown]
# ## Reliability: Cronbach's alpha per index (the paper: 0.93, 0.94, 0.74)

# %%
analysis.cronbach_alpha(responses)

# %% [markdown]
# ## One score per rating and index, then the paper's one-way ANOVA and Fisher's LSD

# %%
scores = analysis.index_scores(responses)
anova = {index: analysis.anova_oneway(part) for index, part in scores.groupby("index")}
lsd = {index: analysis.fisher_lsd(part) for index, part in scores.groupby("index")}
for index, table in anova.items():
    row = table.iloc[0]
    print(f"{index}: F({row.df1}, {row.df2}) = {row.F:.2f}, {analysis.apa_p(row.p)}, eta2 = {row.eta2:.3f}")
lsd["anthropomorphism"]

# %% [markdown]
# ## Figure 6

# %%
fig = analysis.figure6(scores, lsd)
fig

# %% [markdown]
# ## Beyond the paper
# Ratings of one participant are not independent: a mixed model with participant and sentence
# random intercepts; the answers are ordinal: a cumulative-link model; and the nonparametric route.

# %%
correlation = scores[scores["index"] == "correlation"]
mixed = analysis.mixed_model(correlation, reference="proposed")
settings = mixed.attrs["settings"]
print({k: round(v, 3) for k, v in settings.items() if k in ("var_participant", "var_item", "var_residual", "f_F", "f_df2", "f_p")})
print("each method's participant variance:", {m: round(v, 3) for m, v in settings["var_methods"].items()})
mixed

# %%
analysis.ordinal_model(responses[responses["index"] == "correlation"], reference="proposed")

# %%
analysis.friedman_test(correlation), analysis.wilcoxon_holm(correlation, reference="proposed")

# %% [markdown]
# ## Planning the next study: power by simulation
# How often would 30 participants show proposed > random on speech-gesture correlation by
# Fisher's LSD, if the effects were as simulated above?

# %%
analysis.power_analysis("lsd", "correlation", n_simulations=50, participants=30, progress=False)
