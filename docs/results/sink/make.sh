#!/bin/sh
# Run (or resume) the sink study and write this folder: python docs/results/study.py sink [DIR]
set -e
cd "$(dirname "$0")/../../.."
exec "${PYTHON:-.venv/bin/python}" docs/results/study.py sink "$@"
