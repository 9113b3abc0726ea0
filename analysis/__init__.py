"""Statistics of a gesture rating study: reliability, ANOVA, post hoc tests, better models,
figures and the report. Imports no torch: plain pandas in, pandas out."""
