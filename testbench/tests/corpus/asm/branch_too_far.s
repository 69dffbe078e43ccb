a: nop
 .space 40000
 beq $0, $0, a
 halt
