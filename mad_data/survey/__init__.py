"""Questionnaires: the drivers' MDSI (:mod:`mad_data.survey.mdsi`) and the human-evaluation
questionnaires (readers and validity in :mod:`mad_data.survey.questionnaires`, analyses in
:mod:`mad_data.survey.humaneval`); their options in :mod:`mad_data.core.options.survey`."""
