"""Prompt tokenizer (python3-sentencepiece), mirroring
services/encoder/tokenizer.h: "In: What action should the robot take to
{instruction}?\\nOut:", instruction ASCII-lower-cased, BOS first."""

import sentencepiece as spm


def build_prompt(instruction):
    lower = "".join(ch.lower() if "A" <= ch <= "Z" else ch for ch in instruction)
    return f"In: What action should the robot take to {lower}?\nOut:"


class PromptTokenizer:
    def __init__(self, path, max_tokens):
        self.sp = spm.SentencePieceProcessor(model_file=path)
        self.max_tokens = max_tokens

    def encode(self, instruction):
        ids = [self.sp.bos_id()] + self.sp.encode(build_prompt(instruction))
        if len(ids) > self.max_tokens:
            raise ValueError(f"prompt is {len(ids)} tokens, limit {self.max_tokens}")
        return ids
