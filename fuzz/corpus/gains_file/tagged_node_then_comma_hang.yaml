!!inant, sensor effects), never on the
# reported ones. Same budget for every ltßÿÿÿÿûÿÿÿ -Aget 