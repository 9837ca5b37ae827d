<?xml version="1.0" encoding="utf-8"?>
<Pregrasp version="1" name="mouse preshape">
  <Digit1 iState="1" iVelocity="297" iStartTime="0" iSendTime="346"/>
  <Digit2 iState="1" iVelocity="297" iStartTime="0" iSendTime="255"/>
  <Digit3 iState="1" iVelocity="297" iStartTime="0" iSendTime="255"/>
  <Digit4 iState="1" iVelocity="297" iStartTime="0" iSendTime="270"/>
  <Digit5 iState="1" iVelocity="297" iStartTime="0" iSendTime="276"/>
  <Digit6 iState="1" iVelocity="297" iStartTime="0" iSendTime="648"/>
</Pregrasp>
