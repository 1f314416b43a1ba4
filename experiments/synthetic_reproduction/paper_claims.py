"""The catalogue of the paper's claims, with their sentences (the seed paper is in the project's
``shared/seed/`` folder beside the repository, not in it).

Model names are the experiment's (``dtwm``, ``control``, ``touchworld``, ``vtwm``, ``feelworld``,
``taxel_contact``, ``contact_bit``, ``pathway_off`` = DTWM at lambda 0). Metric keys are score
columns; ``lpips*`` resolves to the random-trunk stand-in when no real LPIPS was scored.
Sentences are quoted from the LaTeX source, macros left as they are.
"""

from __future__ import annotations

from dtwm_eval.claims import Claim

S_COMPARE = "§4.2 Comparison with the vision-only baseline and other visual-tactile world models"
S_INPUT = "§4.3 What information in touch matters? (Pressure magnitude improves prediction)"
S_OFF = "§4.3 What information in touch matters? (Some benefit persists without touch at inference)"
S_LOOKS = "§4.4 Visual quality and hand motion"
S_HORIZON = "§4.5 Variation across runs and prediction horizons (Prediction horizon)"
S_PIXEL = "Appendix “PSNR and SSIM” (app:pixelmetrics)"
S_INTRO = "§1 Introduction"

# Where each claim's sentence stands and the sentence, quoted from the LaTeX source (macros
# as they are). A claim names its source by key, so a sentence and its section travel together.
SOURCES = {
    "lowest": (S_COMPARE,
        r"\method{} achieves the lowest LPIPS and LPIPS$_{\text{hand}}$ on both ID and OOD "
        r"clips (\Cref{tab:compare})."),
    "hand": (S_LOOKS,
        r"Against the matched vision-only baseline, touch corrects how far the hands move and how "
        r"large they appear (\Cref{tab:hand:app})."),
    "location": ("Figure 1 (teaser) caption",
        r"Right: we achieve better visual quality of the entire frame and the hand crop, and more "
        r"accurate hand location and motion, than existing visual-tactile world models."),
    "sharp": (S_LOOKS,
        r"Across clips, its predictions also retain more high-frequency content than those of the "
        r"vision-only baseline, although both remain less sharp than the ground truth "
        r"(\Cref{app:sharpness})."),
    "release": (S_INTRO,
        r"In manipulation, whether a grasp holds, an object slips, or a finger reaches a surface "
        r"determines what happens next. [...] a hand whose force holds steady tends to keep its "
        r"grasp, whereas a hand whose force decays or rises is \ForceIncVsSteady{} to "
        r"\ForceDecVsSteady{} times as likely to release it within the next half second"),
    "pixel": (S_PIXEL,
        r"On every split the vision-only baseline has the higher PSNR and SSIM while \method{} has "
        r"the lower LPIPS"),
    "blur": (S_PIXEL,
        r"Blurring the output of \method{} with a Gaussian of increasing width raises its PSNR from "
        r"\SanityDtwmPsnr{} to \SanityBlurThreePsnr{} and its SSIM from \SanityDtwmSsim{} to "
        r"\SanityBlurThreeSsim{}, while its LPIPS rises from \SanityDtwmLpips{} to "
        r"\SanityBlurThreeLpips{}"),
    "horizon": (S_HORIZON,
        r"The LPIPS gap is small in the first predicted chunk and grows in the later chunks on "
        r"both splits (\Cref{fig:horizon,tab:curve:app})."),
    "taxel": (S_INPUT,
        r"Thresholding each pressure taxel keeps the spatial pattern of contact and the "
        r"finger-flexion channels but removes pressure magnitude. This increases full-frame and "
        r"hand-crop LPIPS on both splits."),
    "bit": (S_INPUT,
        r"Replacing the reading with one contact bit per hand, which also discards where the hand is "
        r"pressed and how its fingers are flexed, further increases error and makes the model worse "
        r"than the vision-only baseline."),
    "others": (S_COMPARE,
        r"\method{} instead adds each hand's reading at that hand's image location, and it has "
        r"the lowest perceptual error of the four designs."),
    "others_hand": (S_LOOKS,
        r"\method{} improves all reported hand-behavior metrics over the other visual-tactile "
        r"world models (\Cref{tab:radar:app})."),
    "off": (S_OFF,
        r"This worsens all four perceptual scores relative to using the full reading, but full-frame "
        r"LPIPS remains below the vision-only baseline on both ID and OOD clips."),
}

OTHERS = {"touchworld": "TouchWorld", "vtwm": "VT-WM", "feelworld": "FeelWorld"}


def _c(key, text, a, b, metric, better, source, **kw) -> Claim:
    section, quote = SOURCES[source]
    return Claim(key, text, a, b, metric, better, quote, section, **kw)


CONTROL = (
    _c("control_lpips", "DTWM beats the control: full-frame LPIPS", "dtwm", "control", "lpips",
       "lower", "lowest"),
    _c("control_lpips_hand", "DTWM beats the control: hand-crop LPIPS", "dtwm", "control",
       "lpips_hand", "lower", "lowest"),
    _c("control_iou", "DTWM beats the control: hand-silhouette IoU", "dtwm", "control", "hand_iou",
       "higher", "hand"),
    _c("control_track", "DTWM beats the control: hand-position error from the frame-K position",
       "dtwm", "control", "hand_track_px", "lower", "hand"),
    _c("control_release", "DTWM beats the control: release-timing agreement", "dtwm", "control",
       "release_timing_agree", "higher", "release", basis="argument"),
    _c("control_sharpness", "DTWM keeps more detail than the control: sharpness ratio", "dtwm",
       "control", "sharpness_ratio", "higher", "sharp"),
    _c("control_psnr", "the control has the higher PSNR (the paper: pixel metrics favour it)",
       "control", "dtwm", "psnr", "higher", "pixel"),
    _c("control_ssim", "the control has the higher SSIM (the paper: pixel metrics favour it)",
       "control", "dtwm", "ssim", "higher", "pixel"),
)
BLUR = (
    _c("blur_psnr", "blurring DTWM's output (sigma 3) raises its PSNR", "dtwm", "dtwm", "psnr_blur3",
       "higher", "blur", metric_b="psnr"),
    _c("blur_ssim", "blurring DTWM's output (sigma 3) raises its SSIM", "dtwm", "dtwm", "ssim_blur3",
       "higher", "blur", metric_b="ssim"),
)
HORIZON = _c("horizon", "the DTWM − control gap grows after the first chunk", "dtwm", "control",
             "lpips", "lower", "horizon")
INPUT = (
    _c("input_taxel", "the full reading beats per-taxel contact: LPIPS", "dtwm", "taxel_contact",
       "lpips", "lower", "taxel"),
    _c("input_taxel_hand", "the full reading beats per-taxel contact: hand-crop LPIPS", "dtwm",
       "taxel_contact", "lpips_hand", "lower", "taxel"),
    _c("input_bit", "per-taxel contact beats one contact bit: LPIPS", "taxel_contact", "contact_bit",
       "lpips", "lower", "bit"),
    _c("input_bit_control", "one contact bit is worse than the control: LPIPS", "control",
       "contact_bit", "lpips", "lower", "bit"),
)
OTHER_MODELS = tuple(
    claim for key, name in OTHERS.items() for claim in (
        _c(f"{key}_lpips", f"DTWM beats {name}: LPIPS", "dtwm", key, "lpips", "lower", "others"),
        _c(f"{key}_iou", f"DTWM beats {name}: hand-silhouette IoU", "dtwm", key, "hand_iou",
           "higher", "others_hand"),
        _c(f"{key}_track", f"DTWM beats {name}: hand-position error from frame K", "dtwm", key,
           "hand_track_px", "lower", "location")))
PATHWAY_OFF = (
    _c("off_worse", "pathway_off is worse than DTWM: LPIPS", "dtwm", "pathway_off", "lpips",
       "lower", "off"),
    _c("off_worse_hand", "pathway_off is worse than DTWM: hand-crop LPIPS", "dtwm", "pathway_off",
       "lpips_hand", "lower", "off"),
    _c("off_vs_control", "pathway_off still beats the control: LPIPS", "pathway_off", "control",
       "lpips", "lower", "off"),
)
GROUPS = {"DTWM beats the control": CONTROL, "PSNR and SSIM reward blur": BLUR,
          "The gap grows over the horizon": (HORIZON,),
          "Full reading > per-taxel contact > contact bit": INPUT,
          "DTWM beats TouchWorld, VT-WM and FeelWorld": OTHER_MODELS,
          "pathway_off is worse": PATHWAY_OFF}
ALL_CLAIMS = tuple(c for g in GROUPS.values() for c in g)
