"""Evaluation of goal imaginers: measures of imagined goals and the side-by-side evaluation on a test split."""
