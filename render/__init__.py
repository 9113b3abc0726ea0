"""Speech synthesis (TTS engines, word timings), stick-figure frames and video encoding."""
