"""ConfidenceSelector: the paper's eq. (9), switching when the contact probability is high."""

from handover_drake.criterion.stats import check_confidence
from handover_drake.criterion.transition_selector import CONTACT, FREE, TransitionSelector


class ConfidenceSelector(TransitionSelector):
    """Contact (u1) once P(D <= delta) > delta_p (paper eq. 9 with its intended semantics).

    The printed eq. (9) activates u1 when P <= delta_p; the text ("once P ~ 1 ... switch (2b) to
    (2a)") means the opposite, which is what this implements.  In contact it stays latched,
    unless ``release`` is set: then it returns to free when the separation probability
    P(D > delta) of the lower-bound model (paper footnote 1) exceeds ``release_confidence``, so
    the robot lets go only when it is confident the object has gone (e.g. after placing it).
    Missing evidence gives both probabilities 0, so the mode holds.

    Input ports:
        ``contact_probability`` (1)
        ``separation_probability`` (1): read only when ``release`` is set.
    Output ports:
        ``mode`` (1): 0 free, 1 contact.

    Parameters:
        confidence: delta_p in (0, 1), e.g. 0.99 (paper Section IV).
        period: tick [s].
        release: whether to break contact on the separation probability.
        release_confidence: threshold for breaking contact, in (0, 1); defaults to ``confidence``.
    """

    def __init__(self, confidence: float, period: float, release: bool = False, release_confidence: float | None = None):
        self._confidence = check_confidence(confidence, "ConfidenceSelector: confidence")
        self._release = bool(release)
        self._release_confidence = check_confidence(
            confidence if release_confidence is None else release_confidence,
            "ConfidenceSelector: release_confidence",
        )
        super().__init__(period)
        self._contact = self.DeclareVectorInputPort("contact_probability", 1)
        self._separation = self.DeclareVectorInputPort("separation_probability", 1)

    def next_mode(self, context, mode, discrete_state):
        if mode == FREE:
            return CONTACT if self._contact.Eval(context)[0] > self._confidence else FREE
        if self._release and self._separation.Eval(context)[0] > self._release_confidence:
            return FREE
        return CONTACT
