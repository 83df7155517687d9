"""Questionnaires: the drivers' MDSI (:mod:`mad_data.survey.mdsi`) and the human-evaluation
questionnaires (:mod:`mad_data.survey.humaneval`); their options in :mod:`mad_data.survey.options`."""
