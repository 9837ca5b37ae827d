<?xml version="1.0" encoding="utf-8"?>
<Pregrasp version="1" name="lateral open">
  <Digit1 iState="2" iVelocity="297" iStartTime="0" iSendTime="1188"/>
</Pregrasp>
