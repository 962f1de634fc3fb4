# bash completion for facecap and facecapd (installed as share/bash-completion/completions/{facecap,facecapd}).
# The sub-commands and options come from the program's own --help (CLI11's layout), so they never drift from it;
# option values complete as file names.
_facecap_help_words() {  # PROGRAM [SUBCOMMAND]: the --options, then "SUBCOMMANDS:" and the sub-command names
    "$@" --help 2>/dev/null | awk '
        /^Subcommands:/ { subs = 1; next }
        subs && /^  [a-z]/ { names = names " " $1; next }
        { while (match($0, /--[a-z][a-z0-9-]*/)) { print substr($0, RSTART, RLENGTH); $0 = substr($0, RSTART + RLENGTH) } }
        END { print "SUBCOMMANDS:" names }'
}

_facecap() {
    local cur="${COMP_WORDS[COMP_CWORD]}" prog="${COMP_WORDS[0]}" sub="" i words
    # facecap's sub-command: the first word after the program that is not an option.
    if [[ "${prog##*/}" == facecap ]]; then
        for ((i = 1; i < COMP_CWORD; i++)); do
            [[ "${COMP_WORDS[i]}" != -* ]] && { sub="${COMP_WORDS[i]}"; break; }
        done
    fi
    words="$(_facecap_help_words "$prog" ${sub:+"$sub"})"
    if [[ "$cur" == -* ]]; then
        mapfile -t COMPREPLY < <(compgen -W "$(grep -v '^SUBCOMMANDS:' <<< "$words" | sort -u)" -- "$cur")
    elif [[ "${prog##*/}" == facecap && -z "$sub" ]]; then
        mapfile -t COMPREPLY < <(compgen -W "$(sed -n 's/^SUBCOMMANDS://p' <<< "$words")" -- "$cur")
    else
        mapfile -t COMPREPLY < <(compgen -f -- "$cur")
    fi
}
complete -o filenames -F _facecap facecap facecapd
