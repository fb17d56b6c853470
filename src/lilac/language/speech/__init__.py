"""Speech: push-to-talk words, transcribed on this machine and understood like typed ones.

- ``audio``: any clip FFmpeg decodes, as 16 kHz mono, with a length limit (``SpeechError``);
- ``transcriber``: faster-whisper with the bundled Whisper tiny.en (or ``$LILAC_ASR_MODEL``),
  voice-activity trimming, a decoder prompt of what can be said here, the n best hypotheses;
- ``hearing``: that prompt for an exemplar index, and the choice among the hypotheses;
- ``synth``: espeak-ng voices, speeds and noise (synthetic voices are not people);
- ``testset`` and ``evaluate``: the held-out phrasings spoken, and how often they are understood
  as the typed words are (``lilac language eval --speech``).

Needs the ``speech`` extra (``pip install 'lilac[speech]'``) and, for synthetic speech, espeak-ng.
"""
