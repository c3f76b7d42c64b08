"""The grader's feedback in English and Swedish (``sandbox grade --lang sv``).

English is the source. The grader's own messages live in :data:`MESSAGES` (key → English,
Swedish) and are written with :func:`say`; a lesson's grading.py adds its own phrases as
``SWEDISH = {English template: Swedish template}`` and its questions' ``text_sv``. Templates
have ``{name}`` placeholders, filled with the same values in both languages.

:func:`translate` turns a finished English feedback text into Swedish: the text is cut at its
joints (" — ", "; ", ": " after a function's name) and each piece matched against every template,
its placeholders' values translated in turn. A piece no template matches stays English, so a
missing entry never loses feedback. Words follow docs/glossary.md.
"""
import re

LANGUAGES = ("en", "sv")

MESSAGES = {
    # sandbox/grade.py
    "not_selected": ("not run: not selected", "inte körd: inte vald"),
    "deadline_passed": ("not run: the submission's deadline of {deadline} s passed",
                        "inte körd: inlämningens tidsgräns på {deadline} s har passerat"),
    "earlier_check": ("not run: {function} {why} in an earlier check",
                      "inte körd: {function} {why} i en tidigare kontroll"),
    "why.timed_out": ("timed out", "tog för lång tid"),
    "why.crashed": ("crashed its worker", "kraschade sin arbetsprocess"),
    "load_timed_out": ("loading the submission timed out", "inläsningen av inlämningen tog för lång tid"),
    "load_ended": ("the submission ended its process while loading",
                   "inlämningen avslutade sin process under inläsningen"),
    "at_deadline": ("{why} (the deadline)", "{why} (tidsgränsen)"),
    "reference_used": ("uses the reference implementation: {functions} is the lesson's own function, "
                       "not the submission's work",
                       "använder referensimplementationen: {functions} är lektionens egen funktion, "
                       "inte inlämningens arbete"),
    "check_deadline": ("the check was not finished at the submission's deadline of {deadline} s",
                       "kontrollen var inte klar vid inlämningens tidsgräns på {deadline} s"),
    "check_timeout": ("the check timed out after {timeout} s (an infinite loop, or far too slow)",
                      "kontrollen tog mer än {timeout} s (en oändlig loop, eller alldeles för långsamt)"),
    "check_crashed": ("the check crashed the grader's worker (its process ended)",
                      "kontrollen kraschade rättarens arbetsprocess (processen avslutades)"),
    "unreadable": ("the worker's data cannot be read: {why}", "arbetsprocessens data går inte att läsa: {why}"),
    "misfit": ("the worker's data does not fit the check: {why}",
               "arbetsprocessens data passar inte kontrollen: {why}"),
    "not_implemented": ("not implemented yet — {hint}", "inte implementerad än — {hint}"),
    "unstable": ("the scene became unstable (the guard stopped it): {why}",
                 "scenen blev instabil (vakten stoppade den): {why}"),
    "not_run_yet": ("not run yet (the grader was stopped before it)",
                    "inte körd än (rättaren stoppades innan dess)"),
    "relies_on": ("this check relies on {functions}", "kontrollen bygger på {functions}"),
    "unit.passed": ("{function} passed its unit check", "{function} klarade sin enhetskontroll"),
    "unit.failed": ("{function} failed its unit check", "{function} klarade inte sin enhetskontroll"),
    "unit.not_run": ("{function}'s unit check was not run", "enhetskontrollen av {function} kördes inte"),
    "unit.all_passed": ("every one passed its unit check, so look at how they work together",
                        "alla klarade sina enhetskontroller, så se efter hur de samverkar"),
    # sandbox/exercise.py: comparing a function with the lesson's
    "all_match": ("{name}: all {n} cases match (largest error {error})",
                  "{name}: alla {n} fall stämmer (största fel {error})"),
    "nan_results": ("{name}: {bad} of {n} results are NaN or infinite",
                    "{name}: {bad} av {n} resultat är NaN eller oändliga"),
    "worst_case": ("{name}: {bad} of {n} cases are wrong; worst case #{k}: got {got}, expected {want}",
                   "{name}: {bad} av {n} fall är fel; värsta fallet #{k}: fick {got}, väntat {want}"),
    "all_match_degenerate": ("{name}: all {n} cases match, the degenerate ones too",
                             "{name}: alla {n} fall stämmer, även de degenererade"),
    "rows_wrong": ("{name}: {bad} of {n} cases are wrong{nan}; case #{k}{where}: got {got}, expected {want}",
                   "{name}: {bad} av {n} fall är fel{nan}; fall #{k}{where}: fick {got}, väntat {want}"),
    "rows_nan": (", {bad} of them NaN or infinite", ", {bad} av dem NaN eller oändliga"),
    # the numeric questions
    "answer.no_dict": ("not implemented yet — the exercise file has no ANSWERS dict: add "
                       "ANSWERS = {{'{key}': ...}} with your answer to: {question}",
                       "inte implementerad än — övningsfilen har ingen ANSWERS-dict: lägg till "
                       "ANSWERS = {{'{key}': ...}} med ditt svar på: {question}"),
    "answer.unanswered": ("not implemented yet — ANSWERS['{key}'] is still None: {question}",
                          "inte implementerad än — ANSWERS['{key}'] är fortfarande None: {question}"),
    "answer.not_a_number": ("ANSWERS['{key}'] is not a finite number", "ANSWERS['{key}'] är inget ändligt tal"),
    "answer.right": ("ANSWERS['{key}'] = {value}: right, within ±{rtol}% of the lesson's value",
                     "ANSWERS['{key}'] = {value}: rätt, inom ±{rtol} % av lektionens värde"),
    "answer.too_large": ("ANSWERS['{key}'] = {value} is too large: not within ±{rtol}% of the lesson's value",
                         "ANSWERS['{key}'] = {value} är för stort: inte inom ±{rtol} % av lektionens värde"),
    "answer.too_small": ("ANSWERS['{key}'] = {value} is too small: not within ±{rtol}% of the lesson's value",
                         "ANSWERS['{key}'] = {value} är för litet: inte inom ±{rtol} % av lektionens värde"),
}

def say(message, /, **values):
    """The English message ``message`` of :data:`MESSAGES`, filled in."""
    return MESSAGES[message][0].format(**values)


def placeholders(template):
    """The names of ``template``'s placeholders, sorted."""
    import string
    return sorted({name for _, name, _, _ in string.Formatter().parse(template) if name is not None})


_VALUE = r"(?:(?!; | — |\n).)*?"  # a placeholder's value: never across a joint


def _pattern(template):
    """A regex matching whole texts of ``template``, its placeholders as named groups."""
    import string
    parts, names = [], []
    for literal, name, _, _ in string.Formatter().parse(template):
        parts.append(re.escape(literal))
        if name is not None:
            parts.append(f"(?P={name})" if name in names else f"(?P<{name}>{_VALUE})")
            names.append(name)
    return re.compile("".join(parts) + r"\Z", re.S)


class Catalogue:
    """English → Swedish for the grader's messages and a lesson's own phrases."""

    def __init__(self, pairs=()):
        self.entries = []
        for en, sv in list((en, sv) for en, sv in MESSAGES.values()) + list(pairs):
            self.entries.append((_pattern(en) if "{" in en else None, en, sv))
        # the most specific first: "not implemented yet — {hint}" after the answers' own
        self.entries.sort(key=lambda e: -len(re.sub(r"\{\w*\}", "", e[1])))
        self.literal = {en: sv for pattern, en, sv in self.entries if pattern is None}

    def translate(self, text, depth=0):
        if not text or depth > 6:
            return text
        whole = self._whole(text, depth)
        if whole is not None:
            return whole
        for joint in (" — ", "; ", "\n"):
            if joint in text:
                pieces, out, i = text.split(joint), [], 0
                while i < len(pieces):  # the longest run of pieces that one template says (it may hold a joint)
                    for j in range(len(pieces), i, -1):
                        said = self._whole(joint.join(pieces[i:j]), depth) if j > i + 1 else None
                        if said is not None:
                            out.append(said)
                            i = j
                            break
                    else:
                        out.append(self.translate(pieces[i], depth + 1))
                        i += 1
                if out != pieces:
                    return joint.join(out)
        return text

    def _whole(self, text, depth):
        """``text`` translated by one template that says all of it, or None."""
        if text in self.literal:
            return self.literal[text]
        for pattern, en, sv in self.entries:
            m = pattern.match(text) if pattern is not None else None
            if m:
                return sv.format(**{k: self.translate(v, depth + 1) for k, v in m.groupdict().items()})
        return None


def catalogue(grading):
    """The catalogue for a lesson's grading module: the grader's messages, its SWEDISH table and
    its questions' texts."""
    pairs = list(getattr(grading, "SWEDISH", {}).items())
    for q in getattr(grading, "QUESTIONS", ()):
        pairs.append((q.text, q.text_sv))
        pairs += [(meaning, meaning_sv) for _, meaning, meaning_sv in q.mistakes]
    return Catalogue(pairs)


def check_language(lang):
    from .errors import ParamError
    if lang not in LANGUAGES:
        raise ParamError(f"--lang {lang!r} is not allowed; languages: {', '.join(LANGUAGES)}")
    return lang
