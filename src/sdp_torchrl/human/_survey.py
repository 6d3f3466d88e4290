"""The demographic survey's questions and the validation of its answers.

The paper's participants "filled out a demographic survey which included questions
pertaining to their age, race/ethnicity, education level completed, and area of
expertise" (Appendix, Human Subject Study Details), and the results are broken down by
gender, age, education (tab:AUC_demographics) and CS vs non-CS background
(tab:cs_vs_non_cs). Every question can be answered "prefer not to say". The labelling
page's final screen (``_server``) and the form server (``_form``) both ask these
questions; this module imports neither.
"""

from __future__ import annotations

from typing import Any

PREFER_NOT = "prefer_not_to_say"
# The paper's age bins are 18-24, 25-30 and 50-70 (its tables pool 18-30); 31-49 and 71+
# are chosen to close the gaps. No bin under 18: the study is for adults.
AGE_RANGES = ("18-24", "25-30", "31-49", "50-70", "71+")
GENDERS = ("female", "male", "non_binary", "other")
# The paper's groups (South Asian, East Asian, White, Middle Eastern or North African,
# multi-racial) plus common others; several may be picked (multi-racial = more than one).
ETHNICITIES = ("black", "east_asian", "hispanic_or_latino", "indigenous",
               "middle_eastern_or_north_african", "south_asian", "southeast_asian", "white",
               "other")
# The paper's levels (high school diploma, Bachelor's, Master's) plus the neighbours.
EDUCATION = ("less_than_high_school", "high_school", "bachelors", "masters", "doctorate",
             "other")
# tab:cs_vs_non_cs: AI/ML and other CS topics count as CS.
EXPERTISE = ("ai_ml", "other_cs", "non_cs")
CS_EXPERTISE = frozenset({"ai_ml", "other_cs"})

FIELDS: dict[str, tuple[str, ...]] = {
    "age_range": AGE_RANGES,
    "gender": GENDERS,
    "education": EDUCATION,
    "expertise": EXPERTISE,
}
MULTI_FIELDS: dict[str, tuple[str, ...]] = {"ethnicity": ETHNICITIES}


def survey_questions() -> list[dict[str, Any]]:
    """The survey's questions as the labelling page's final screen builds its form from:
    name, options (``"prefer_not_to_say"`` last) and whether several may be picked.

    Examples:
        >>> [q["name"] for q in survey_questions()][-1], survey_questions()[0]["multiple"]
        ('ethnicity', False)
    """
    return [{"name": name, "options": [*options, PREFER_NOT], "multiple": multiple}
            for fields, multiple in ((FIELDS, False), (MULTI_FIELDS, True))
            for name, options in fields.items()]


def validate_form(body: Any) -> dict[str, Any]:
    """The survey answers in ``body``, checked; every field is required.

    Single-choice fields take one of their options or ``"prefer_not_to_say"``;
    ``ethnicity`` takes a non-empty list of distinct options, or ``["prefer_not_to_say"]``
    alone.

    Args:
        body: the decoded JSON the page sent.

    Raises:
        ValueError: a field is missing, unknown or has a value outside its options.

    Examples:
        >>> validate_form({"age_range": "25-30", "gender": "prefer_not_to_say",
        ...                "education": "masters", "expertise": "non_cs",
        ...                "ethnicity": ["white"]})["expertise"]
        'non_cs'
    """
    if not isinstance(body, dict):
        raise ValueError("the body must be a JSON object")
    known = set(FIELDS) | set(MULTI_FIELDS)
    unknown = sorted(set(body) - known)
    if unknown:
        raise ValueError(f"unknown field(s) {unknown}; the survey has {sorted(known)}")
    out: dict[str, Any] = {}
    for name, options in FIELDS.items():
        value = body.get(name)
        if value not in (*options, PREFER_NOT):
            raise ValueError(f"{name} must be one of {[*options, PREFER_NOT]}, got {value!r}")
        out[name] = value
    for name, options in MULTI_FIELDS.items():
        value = body.get(name)
        if (not isinstance(value, list) or not value
                or not all(isinstance(v, str) for v in value) or len(set(value)) != len(value)):
            raise ValueError(f"{name} must be a non-empty list of distinct options")
        if PREFER_NOT in value and len(value) > 1:
            raise ValueError(f"{name}: {PREFER_NOT!r} cannot be combined with other options")
        bad = [v for v in value if v not in (*options, PREFER_NOT)]
        if bad:
            raise ValueError(f"{name}: {bad} not among {[*options, PREFER_NOT]}")
        out[name] = sorted(value)
    return out


def cs_background(record: dict[str, Any]) -> str | None:
    """``"CS"`` or ``"Non-CS"`` as tab:cs_vs_non_cs groups a survey record; None if unsaid.

    Examples:
        >>> cs_background({"expertise": "ai_ml"}), cs_background({"expertise": "non_cs"})
        ('CS', 'Non-CS')
    """
    expertise = record.get("expertise")
    if expertise in CS_EXPERTISE:
        return "CS"
    return "Non-CS" if expertise == "non_cs" else None
