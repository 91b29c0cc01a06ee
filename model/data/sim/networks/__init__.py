"""Committed SUMO networks (data files only; see README.md). A package so that they ship."""
